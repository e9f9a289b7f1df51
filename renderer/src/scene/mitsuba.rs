//! Import of a Mitsuba 3 XML subset into our scene description.
//!
//! [`parse_mitsuba_xml`] reads the text of a Mitsuba scene file and returns the same
//! [`SceneDescription`] a JSON file would give, with warnings about anything that will
//! render differently from Mitsuba. Everything outside the subset below is an error
//! naming the element, attribute or property and its line — never a silent skip — and so
//! is a property a supported plugin does not know. Defaults are Mitsuba's, written into
//! the description explicitly wherever ours differ.
//!
//! # The subset
//!
//! | element | `type` | properties | in our format |
//! |---------|--------|------------|---------------|
//! | `scene` | — | attribute `version` 2.x or 3.x | the description (`version: 1`) |
//! | `default` | — | attributes `name`, `value` | `$name` in later attributes is replaced by `value` |
//! | `integrator` | `path`, `volpath`, `volpathmis` | `integer max_depth` (-1), `integer rr_depth` (5), `boolean hide_emitters` (false) | `integrator` of the same type; no element: `path` |
//! | `sensor` | `perspective` | `float fov`, `string fov_axis` (`"x"`), `string focal_length` (`"50mm"`, when there is no `fov`), `float near_clip`/`far_clip` (ignored), `transform to_world` | `camera` |
//! | `film` (in the sensor) | `hdrfilm` | `integer width` (768), `integer height` (576), `string pixel_format`/`component_format`/`file_format` (ignored) | camera `width`, `height` |
//! | `rfilter` (in the film) | `box` | — | our box pixel filter |
//! | `sampler` (in the sensor) | `independent`, `stratified`, `multijitter`, `orthogonal`, `ldsampler` | `integer sample_count` (4), `integer seed` (0) | `sampler.type`, `sampler.spp`, `sampler.seed` |
//! | `bsdf` | `diffuse` | colour `reflectance` (0.5) | `diffuse` |
//! | | `twosided` | one nested `bsdf` or `ref` | `twosided` |
//! | | `dielectric` | `int_ior` (`"bk7"`), `ext_ior` (`"air"`): a float or a named index | `dielectric` |
//! | | `roughdielectric` | as `dielectric`, plus the roughness properties | `rough_dielectric` |
//! | | `conductor` | `string material` (`"none"`), or colours `eta`, `k` | `conductor` |
//! | | `roughconductor` | as `conductor`, plus the roughness properties | `rough_conductor` |
//! | | `null` | — | `null` |
//! | (roughness) | | `float alpha` (0.1) or equal `alpha_u`/`alpha_v`, `string distribution` (`"beckmann"`), `boolean sample_visible` (ignored) | `alpha`, `distribution` |
//! | `shape` | `obj` | `string filename`, `boolean face_normals`, `boolean flip_normals`, `transform to_world` | `obj` (`path` as written) |
//! | | `sphere` | `point center` (0), `float radius` (1), `boolean flip_normals`, `transform to_world` | `sphere` |
//! | | `rectangle`, `cube` | `boolean flip_normals`, `transform to_world` | `rectangle`, `cube` |
//! | (in a shape) | | a `bsdf` or `<ref id>`; `emitter type="area"`; `medium name="interior"/"exterior"` or `<ref name id>` | `material`, `emitter`, `interior`, `exterior` |
//! | `emitter` (in a shape) | `area` | colour `radiance` (1) | `emitter: {type: area, two_sided: false}` |
//! | `emitter` | `constant` | colour `radiance` (1) | light `constant` |
//! | | `point` | `point position` or `transform to_world`, colour `intensity` (1) | light `point` |
//! | | `directional` | `vector direction` or `transform to_world`, colour `irradiance` (1) | light `directional` |
//! | `medium` | `homogeneous` | colours `sigma_t` (1), `albedo` (0.75), `float scale` (1), nested `phase` | `media` entry `homogeneous` |
//! | | `heterogeneous` | nested `volume name="sigma_t"` (required), colour `albedo` (0.75) or nested `volume name="albedo"`, `float scale` (1), nested `phase` | `media` entry `grid`: `sigma_t` 1, the volume's samples as `density` |
//! | `volume` (in a medium) | `gridvolume` (`sigma_t`) | `string filename` (required), `transform to_world` (translate and scale only), `string filter_type` (`"trilinear"` only), `string wrap_mode` (`"clamp"` only), `boolean use_grid_bbox` (`false` only), `boolean raw`/`accel` (ignored) | `density: {type: file, path}` (`path` as written), `min`, `max` |
//! | | `constvolume` (`albedo`) | colour `value` (1), `transform to_world` (ignored: a constant) | `albedo` |
//! | `phase` (in a medium) | `isotropic`, `hg` | `float g` (0.8) | `phase` |
//!
//! Values: `float` (an `integer` is accepted where a float is expected), `integer`,
//! `boolean` (`true`/`false`), `string`, `rgb` (`value="r, g, b"`, `"r g b"` or one grey
//! number), `spectrum` (only one uniform value: a grey), `point`/`vector` (`x`/`y`/`z`
//! attributes, missing ones 0, or `value` with one or three numbers). A colour property
//! takes `rgb`, `spectrum` or `float`. Every number must be finite. `transform` children
//! are `translate` (`x`/`y`/`z` or `value`), `scale` (`value` with one or three numbers,
//! or `x`/`y`/`z`, missing ones 1), `rotate` (axis as `x`/`y`/`z` or `value`, `angle` in
//! degrees), `matrix` (16 numbers, row-major, last row `0 0 0 1`) and `lookat`
//! (`origin`, `target`, `up`), kept as our [`TransformStep`] list in document order:
//! Mitsuba applies each later child after the earlier ones, as our list does.
//!
//! `<ref id>` may name a `bsdf` or `medium` defined anywhere in the file, before or after
//! the reference. `$name` is replaced by the first `<default name>` that comes before
//! the attribute in the file (the longest name that matches, as Mitsuba does); an
//! undefined `$name` is an error. There is no command line to override defaults here.
//!
//! # Conversions that are not one-to-one
//!
//! - **Camera.** Mitsuba places the camera by a `to_world` matrix M (camera frame: `+z`
//!   forward, `+y` up; the image's `+x` is the camera's `-x`). Our camera is built from
//!   eye, look-at point and up exactly like Mitsuba's `lookat`, so a `to_world` that is
//!   one `lookat` is copied across unchanged; any other transform becomes eye = M(0,0,0),
//!   look_at = M(0,0,1), up = M's `y` axis (normalised). M's linear part must be a
//!   rotation times a positive uniform scale (within 1e-4 relative): a mirrored or
//!   sheared camera cannot be expressed and is an error.
//! - **Field of view.** Without `fov`, Mitsuba uses a 50 mm lens on 35 mm film (or
//!   `focal_length`): imported as the equivalent diagonal field of view,
//!   `2 atan(sqrt(36² + 24²) / (2 f))`, with `fov_axis: "diagonal"`. `fov_axis` is always
//!   written, since our default (`"y"`) is not Mitsuba's (`"x"`).
//! - **Pixel filter.** We have only a box filter. A film without `rfilter` (or a sensor
//!   without a film) would use Mitsuba's gaussian: imported with the box filter and a
//!   warning.
//! - **Samplers.** `independent` becomes our `independent` sampler, and Mitsuba's
//!   stratified samplers (`stratified`, `multijitter`, `orthogonal`, `ldsampler`) our
//!   `sobol` (Owen-scrambled Sobol' points, the closest to `ldsampler`'s scrambled
//!   (0, 2)-sequences), with the same sample count and seed: the expected image is the
//!   same, the noise is not.
//! - **Named values.** Named indices of refraction become numbers (Mitsuba's table, see
//!   `NAMED_IORS`). Conductor presets `Au`, `Ag`, `Cu`, `Al` become our metals `gold`,
//!   `silver`, `copper`, `aluminium`, whose indices are taken at the RGB band centres
//!   (Mitsuba, in RGB mode, reduces its spectra differently: colours differ slightly).
//!   `none` is a perfect mirror (no index).
//! - **Conductor index.** Mitsuba's `k` defaults to 1 when `eta` is given (ours to 0), so
//!   it is written explicitly. `k` alone means Mitsuba's `eta` = 0, for which every `k`
//!   reflects all light: imported as the perfect mirror.
//! - **Microfacets.** Mitsuba's default distribution is Beckmann (ours GGX): always
//!   written. `sample_visible` changes only Mitsuba's noise (we always sample visible
//!   normals). Energy compensation is off, as Mitsuba has none.
//! - **Spectra.** A uniform `spectrum` is the same grey in every channel.
//! - **Phase.** Mitsuba's `hg` defaults to g = 0.8 (ours 0): always written.
//! - **Grid media.** A `gridvolume` fills the box its `to_world` makes of the unit cube
//!   `[0, 1]^3` (the unit cube itself without one). Mitsuba 3 ignores the bounding box in
//!   the `.vol` header unless `use_grid_bbox` is set (checked against Mitsuba 3.9.1), and
//!   so does the import: `min` = M(0,0,0), `max` = M(1,1,1). Our grid is axis-aligned with
//!   its first sample at `min`, so a `to_world` that rotates, shears or mirrors (a
//!   negative scale) is an error; `use_grid_bbox = true` is too (the importer reads no
//!   files). Mitsuba's extinction is `scale` times the interpolated volume, ours `scale`
//!   times `sigma_t` times the density, so the volume's samples become the density at
//!   `sigma_t` 1. Both put the samples at the voxel centres, interpolate trilinearly
//!   and clamp at the faces, and are empty outside the box. The `.vol` file is read when
//!   the scene is built: version 3, float32, one channel (a three-channel extinction is
//!   an error there). Our grid has one albedo, so an albedo `gridvolume` is an error. A
//!   constant `sigma_t` (or none: Mitsuba's 1) is an error too: Mitsuba makes it a
//!   `constvolume`, which confines the medium to the unit cube (`homogeneous` is the
//!   medium of constant coefficients).
//! - **Materials.** A top-level or nested `bsdf` with an `id` is the material of that
//!   name. An anonymous `bsdf` nested in a shape gets the name `shape<i>_bsdf`, with `<i>`
//!   the shape's index in `shapes` (from 0), and a nested anonymous medium
//!   `shape<i>_interior` or `shape<i>_exterior`; a shape without a bsdf gets Mitsuba's
//!   default, a diffuse 0.5 material named `default_diffuse`. A generated name that an
//!   `id` already uses gets a suffix `_2`, `_3`, ... Every shape is given its material
//!   explicitly, so an OBJ's MTL materials are ignored, as Mitsuba ignores them.
//! - **Directional light by `to_world`**: the direction is M's `+z` axis (normalised);
//!   a point light by `to_world` sits at M(0,0,0).

use std::cell::Cell;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::PathBuf;

use glam::{DMat3, DMat4, DVec3};
use roxmltree::{Document, Node};

use super::{
    CameraDescription, ColorValue, ConductorIndex, DistributionName, EmitterDescription,
    IntegratorDescription, LightDescription, LightSampling, MaterialDescription, MediumDescription,
    PathSettings, PhaseDescription, SamplerDescription, SamplerKind, SceneDescription, SceneError,
    ShapeCommon, ShapeDescription, TransformStep, VolumeData, SCENE_VERSION,
};

/// A Mitsuba scene converted to our description, with what the conversion noticed.
#[derive(Debug, Clone, PartialEq)]
pub struct MitsubaImport {
    /// The scene.
    pub scene: SceneDescription,
    /// Things that are rendered differently from Mitsuba, to tell the user.
    pub warnings: Vec<String>,
}

/// Convert the text of a Mitsuba 3 (or 2) scene file.
///
/// Errors carry the 1-based line of the offending element or attribute (the caller adds
/// the file name) and name it; see the module documentation for the subset.
pub fn parse_mitsuba_xml(text: &str) -> Result<MitsubaImport, SceneError> {
    let doc = Document::parse(text).map_err(|e| {
        SceneError::new(format!("malformed XML: {e}")).at_line(e.pos().row as usize)
    })?;
    Importer::new(&doc)?.run()
}

/// Mitsuba's table of named indices of refraction (`int_ior`/`ext_ior` as a string),
/// looked up case-insensitively.
const NAMED_IORS: &[(&str, f64)] = &[
    ("vacuum", 1.0),
    ("helium", 1.00004),
    ("hydrogen", 1.00013),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.575),
    ("diamond", 2.419),
];

/// Mitsuba conductor presets we can express, and our metal for each (`None`: Mitsuba's
/// `"none"`, a perfect mirror). Case-sensitive, as in Mitsuba.
const CONDUCTOR_PRESETS: &[(&str, Option<&str>)] = &[
    ("none", None),
    ("Au", Some("gold")),
    ("Ag", Some("silver")),
    ("Cu", Some("copper")),
    ("Al", Some("aluminium")),
];

/// Elements that hold one property value (`<float name="..." value="..."/>`).
const VALUE_TAGS: &[&str] = &[
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "point",
    "vector",
    "transform",
];

/// Elements that are (or refer to) plugin objects. Only some are supported where they
/// appear; the rest get an error from the plugin that finds them.
const OBJECT_TAGS: &[&str] = &[
    "bsdf",
    "emitter",
    "medium",
    "phase",
    "film",
    "sampler",
    "rfilter",
    "ref",
    "shape",
    "sensor",
    "integrator",
    "texture",
    "volume",
];

/// Relative tolerance of the camera check "rotation times uniform scale": files write
/// matrices with about six digits, and a shear of 1e-4 is far below a pixel.
const SIMILARITY_TOLERANCE: f64 = 1e-4;

/// 1-based line of a node.
fn line_of(node: Node) -> usize {
    node.document().text_pos_at(node.range().start).row as usize
}

/// An error at a node's line.
fn error_at(node: Node, message: impl Into<String>) -> SceneError {
    SceneError::new(message).at_line(line_of(node))
}

/// The element as it is written, for messages: `<bsdf type="diffuse" id="white">`.
fn describe(node: Node) -> String {
    let mut text = format!("<{}", node.tag_name().name());
    for key in ["type", "name", "id"] {
        if let Some(value) = node.attribute(key) {
            text.push_str(&format!(" {key}=\"{value}\""));
        }
    }
    text.push('>');
    text
}

fn elements<'a, 'i>(node: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children().filter(|c| c.is_element())
}

/// Text other than white space inside an element has no meaning in Mitsuba's format.
fn check_no_text(node: Node) -> Result<(), SceneError> {
    for child in node.children() {
        if let Some(text) = child.text().filter(|_| child.is_text()) {
            if !text.trim().is_empty() {
                return Err(error_at(
                    child,
                    format!(
                        "{}: unexpected text `{}`",
                        describe(node),
                        text.trim().chars().take(40).collect::<String>()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Reject attributes a element does not have.
fn check_attributes(node: Node, allowed: &[&str]) -> Result<(), SceneError> {
    for attribute in node.attributes() {
        if !allowed.contains(&attribute.name()) {
            let line = node.document().text_pos_at(attribute.range().start).row as usize;
            let allowed = if allowed.is_empty() {
                "none".to_string()
            } else {
                allowed.join(", ")
            };
            return Err(SceneError::new(format!(
                "{}: unknown attribute `{}` (allowed here: {allowed})",
                describe(node),
                attribute.name()
            ))
            .at_line(line));
        }
    }
    Ok(())
}

/// A number as Mitsuba writes them; `None` unless finite.
fn parse_number(text: &str) -> Option<f64> {
    text.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// A `<default>`: `$name` in attributes after `start` is replaced by `value`.
struct Param {
    start: usize,
    name: String,
    value: String,
    used: Cell<bool>,
}

/// One property of a plugin: its name, value and element.
struct Property<'a, 'i> {
    name: String,
    value: Value,
    node: Node<'a, 'i>,
}

/// The value of a property element.
#[derive(Debug, Clone)]
enum Value {
    Float(f64),
    Integer(i64),
    Boolean(bool),
    Text(String),
    Rgb(ColorValue),
    Spectrum(f64),
    Point([f64; 3]),
    Vector([f64; 3]),
    Transform(Vec<TransformStep>),
}

impl Value {
    fn tag(&self) -> &'static str {
        match self {
            Value::Float(_) => "float",
            Value::Integer(_) => "integer",
            Value::Boolean(_) => "boolean",
            Value::Text(_) => "string",
            Value::Rgb(_) => "rgb",
            Value::Spectrum(_) => "spectrum",
            Value::Point(_) => "point",
            Value::Vector(_) => "vector",
            Value::Transform(_) => "transform",
        }
    }
}

/// A plugin element read into its properties (checked against the names the plugin
/// knows) and its nested objects (for the caller to accept or reject).
struct Plugin<'a, 'i> {
    node: Node<'a, 'i>,
    what: String,
    properties: Vec<Property<'a, 'i>>,
    children: Vec<Node<'a, 'i>>,
}

impl<'a, 'i> Plugin<'a, 'i> {
    fn get(&self, name: &str) -> Option<&Property<'a, 'i>> {
        self.properties.iter().find(|p| p.name == name)
    }

    fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }

    fn wrong_type(&self, p: &Property, expected: &str) -> SceneError {
        error_at(
            p.node,
            format!(
                "{}: property `{}` of {} must be {expected}, not <{}>",
                describe(p.node),
                p.name,
                self.what,
                p.value.tag()
            ),
        )
    }

    fn float(&self, name: &str) -> Result<Option<f64>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match p.value {
            Value::Float(v) => Ok(Some(v)),
            Value::Integer(v) => Ok(Some(v as f64)),
            _ => Err(self.wrong_type(p, "a <float>")),
        }
    }

    fn integer(&self, name: &str) -> Result<Option<i64>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match p.value {
            Value::Integer(v) => Ok(Some(v)),
            _ => Err(self.wrong_type(p, "an <integer>")),
        }
    }

    fn boolean(&self, name: &str) -> Result<Option<bool>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match p.value {
            Value::Boolean(v) => Ok(Some(v)),
            _ => Err(self.wrong_type(p, "a <boolean>")),
        }
    }

    fn string(&self, name: &str) -> Result<Option<String>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match &p.value {
            Value::Text(v) => Ok(Some(v.clone())),
            _ => Err(self.wrong_type(p, "a <string>")),
        }
    }

    fn color(&self, name: &str) -> Result<Option<ColorValue>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match p.value {
            Value::Rgb(c) => Ok(Some(c)),
            Value::Spectrum(v) | Value::Float(v) => Ok(Some(ColorValue::Grey(v))),
            _ => Err(self.wrong_type(p, "an <rgb>, a uniform <spectrum> or a <float>")),
        }
    }

    fn vector(&self, name: &str) -> Result<Option<[f64; 3]>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match p.value {
            Value::Point(v) | Value::Vector(v) => Ok(Some(v)),
            _ => Err(self.wrong_type(p, "a <point> or <vector>")),
        }
    }

    fn transform(&self, name: &str) -> Result<Option<Vec<TransformStep>>, SceneError> {
        let Some(p) = self.get(name) else {
            return Ok(None);
        };
        match &p.value {
            Value::Transform(steps) => Ok(Some(steps.clone())),
            _ => Err(self.wrong_type(p, "a <transform>")),
        }
    }

    /// An error at the property's element (or at the plugin when it is absent).
    fn error(&self, name: &str, message: impl Into<String>) -> SceneError {
        let node = self.get(name).map_or(self.node, |p| p.node);
        error_at(node, format!("{}: {}", self.what, message.into()))
    }

    fn no_children(&self) -> Result<(), SceneError> {
        match self.children.first() {
            Some(&child) => Err(self.unexpected_child(child)),
            None => Ok(()),
        }
    }

    fn unexpected_child(&self, child: Node) -> SceneError {
        error_at(
            child,
            format!(
                "{}: a nested {} is not supported here",
                self.what,
                describe(child)
            ),
        )
    }
}

/// Which of a shape's media a nested medium or a reference sets.
#[derive(Clone, Copy, PartialEq)]
enum Side {
    Interior,
    Exterior,
}

/// The conversion state: defaults, the objects that have ids, and what is built.
struct Importer<'a, 'i> {
    root: Node<'a, 'i>,
    params: Vec<Param>,
    /// Every plugin element with an `id`, by id.
    ids: HashMap<String, Node<'a, 'i>>,
    /// Names in use in `materials` and `media` (all ids and generated names).
    taken: HashSet<String>,
    /// Ids whose conversion is under way (to catch a bsdf that contains itself).
    converting: HashSet<String>,
    materials: BTreeMap<String, MaterialDescription>,
    media: BTreeMap<String, MediumDescription>,
    shapes: Vec<ShapeDescription>,
    lights: Vec<LightDescription>,
    default_material: Option<String>,
    warnings: Vec<String>,
}

impl<'a, 'i> Importer<'a, 'i> {
    /// Check the root, read the defaults and index the ids.
    fn new(doc: &'a Document<'i>) -> Result<Self, SceneError> {
        let root = doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(error_at(
                root,
                format!(
                    "the root element is {}; a Mitsuba scene file starts with <scene>",
                    describe(root)
                ),
            ));
        }
        let mut importer = Importer {
            root,
            params: Vec::new(),
            ids: HashMap::new(),
            taken: HashSet::new(),
            converting: HashSet::new(),
            materials: BTreeMap::new(),
            media: BTreeMap::new(),
            shapes: Vec::new(),
            lights: Vec::new(),
            default_material: None,
            warnings: Vec::new(),
        };
        check_attributes(root, &["version"])?;
        check_no_text(root)?;
        let version = importer.required_attr(root, "version")?;
        let parts: Vec<Option<u32>> = version.split('.').map(|p| p.parse().ok()).collect();
        let major = if parts.iter().all(Option::is_some) {
            parts[0]
        } else {
            None
        };
        if !matches!(major, Some(2) | Some(3)) {
            return Err(error_at(
                root,
                format!(
                    "<scene version=\"{version}\">: only Mitsuba 2.x and 3.x scene files are \
                     supported"
                ),
            ));
        }
        importer.read_defaults()?;
        importer.index_ids()?;
        Ok(importer)
    }

    /// Read the top-level `<default>`s in order; the first of a name wins, as in Mitsuba.
    fn read_defaults(&mut self) -> Result<(), SceneError> {
        for node in self
            .root
            .descendants()
            .filter(|n| n.has_tag_name("default"))
        {
            if node.parent() != Some(self.root) {
                return Err(error_at(
                    node,
                    "<default> is supported only at the top level of the <scene>",
                ));
            }
            check_attributes(node, &["name", "value"])?;
            check_no_text(node)?;
            let name = node.attribute("name").unwrap_or("");
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(error_at(
                    node,
                    format!(
                        "<default name=\"{name}\">: a parameter name is letters, digits and `_`"
                    ),
                ));
            }
            let value = self.required_attr(node, "value")?;
            if self.params.iter().any(|p| p.name == name) {
                self.warnings.push(format!(
                    "line {}: <default name=\"{name}\"> is given again; the first value is \
                     used, as in Mitsuba",
                    line_of(node)
                ));
                continue;
            }
            self.params.push(Param {
                start: node.range().start,
                name: name.to_string(),
                value,
                used: Cell::new(false),
            });
        }
        Ok(())
    }

    /// Index every plugin element with an `id`; ids are unique across the file.
    fn index_ids(&mut self) -> Result<(), SceneError> {
        for node in self.root.descendants().filter(|n| n.is_element()) {
            if !OBJECT_TAGS.contains(&node.tag_name().name()) || node.has_tag_name("ref") {
                continue;
            }
            let Some(id) = self.attr(node, "id")? else {
                continue;
            };
            if id.is_empty() {
                return Err(error_at(node, format!("{}: empty `id`", describe(node))));
            }
            if let Some(first) = self.ids.get(&id) {
                return Err(error_at(
                    node,
                    format!(
                        "{}: id `{id}` is already used by {} on line {}",
                        describe(node),
                        describe(*first),
                        line_of(*first)
                    ),
                ));
            }
            self.taken.insert(id.clone());
            self.ids.insert(id, node);
        }
        Ok(())
    }

    fn run(mut self) -> Result<MitsubaImport, SceneError> {
        let mut integrator = None;
        let mut sensor = None;
        for node in elements(self.root) {
            match node.tag_name().name() {
                "default" => {}
                "integrator" => {
                    if integrator.is_some() {
                        return Err(error_at(
                            node,
                            "a second <integrator>: only one is supported",
                        ));
                    }
                    integrator = Some(self.integrator(node)?);
                }
                "sensor" => {
                    if sensor.is_some() {
                        return Err(error_at(node, "a second <sensor>: only one is supported"));
                    }
                    sensor = Some(self.sensor(node)?);
                }
                "bsdf" => match self.attr(node, "id")? {
                    Some(id) => {
                        self.material_by_id(&id, node)?;
                    }
                    None => {
                        self.bsdf(node)?;
                        self.warnings.push(format!(
                            "line {}: {} at the top level has no id, so no shape can use it; \
                             skipped",
                            line_of(node),
                            describe(node)
                        ));
                    }
                },
                "medium" => match self.attr(node, "id")? {
                    Some(id) => {
                        self.medium_by_id(&id, node)?;
                    }
                    None => {
                        self.medium(node)?;
                        self.warnings.push(format!(
                            "line {}: {} at the top level has no id, so no shape can use it; \
                             skipped",
                            line_of(node),
                            describe(node)
                        ));
                    }
                },
                "shape" => {
                    let shape = self.shape(node)?;
                    self.shapes.push(shape);
                }
                "emitter" => {
                    let light = self.light(node)?;
                    self.lights.push(light);
                }
                _ => {
                    return Err(error_at(
                        node,
                        format!(
                            "unsupported element {} at the top level of the scene (supported: \
                             default, integrator, sensor, bsdf, medium, shape, emitter)",
                            describe(node)
                        ),
                    ))
                }
            }
        }
        let Some((camera, sampler)) = sensor else {
            return Err(error_at(
                self.root,
                "the scene has no <sensor>: a camera is required",
            ));
        };
        for param in self.params.iter().filter(|p| !p.used.get()) {
            self.warnings
                .push(format!("<default name=\"{}\"> is never used", param.name));
        }
        Ok(MitsubaImport {
            scene: SceneDescription {
                version: SCENE_VERSION,
                camera,
                integrator: integrator.unwrap_or_default(),
                sampler,
                materials: self.materials,
                media: self.media,
                shapes: self.shapes,
                lights: self.lights,
            },
            warnings: self.warnings,
        })
    }

    // ---------------------------------------------------------------------------------
    // Attributes and values

    /// Replace `$name` by the value of the first `<default>` of that name before `node`
    /// (the longest name that matches).
    fn substitute(&self, node: Node, raw: &str) -> Result<String, SceneError> {
        if !raw.contains('$') {
            return Ok(raw.to_string());
        }
        let at = node.range().start;
        let mut out = String::new();
        let mut rest = raw;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let best = self
                .params
                .iter()
                .filter(|p| p.start < at && after.starts_with(p.name.as_str()))
                .max_by_key(|p| p.name.len());
            let Some(param) = best else {
                let name: String = after
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                return Err(error_at(
                    node,
                    format!(
                        "{}: `${name}` is not defined (no <default name=\"{name}\"> before \
                         this line)",
                        describe(node)
                    ),
                ));
            };
            param.used.set(true);
            out.push_str(&param.value);
            rest = &after[param.name.len()..];
        }
        out.push_str(rest);
        Ok(out)
    }

    fn attr(&self, node: Node, name: &str) -> Result<Option<String>, SceneError> {
        node.attribute(name)
            .map(|raw| self.substitute(node, raw))
            .transpose()
    }

    fn required_attr(&self, node: Node, name: &str) -> Result<String, SceneError> {
        self.attr(node, name)?.ok_or_else(|| {
            error_at(
                node,
                format!("{}: missing attribute `{name}`", describe(node)),
            )
        })
    }

    fn number(&self, node: Node, attr: &str) -> Result<f64, SceneError> {
        let text = self.required_attr(node, attr)?;
        parse_number(&text).ok_or_else(|| {
            error_at(
                node,
                format!(
                    "{}: {attr}=\"{text}\" is not a finite number",
                    describe(node)
                ),
            )
        })
    }

    /// A list of numbers separated by commas and/or white space.
    fn numbers(&self, node: Node, attr: &str) -> Result<Vec<f64>, SceneError> {
        let text = self.required_attr(node, attr)?;
        text.split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .map(|t| {
                parse_number(t).ok_or_else(|| {
                    error_at(
                        node,
                        format!(
                            "{}: `{t}` in {attr}=\"{text}\" is not a finite number",
                            describe(node)
                        ),
                    )
                })
            })
            .collect()
    }

    /// Three numbers: one or three in `value`, or `x`/`y`/`z` (missing ones `default`).
    fn xyz(&self, node: Node, default: f64) -> Result<[f64; 3], SceneError> {
        if node.attribute("value").is_some() {
            if ["x", "y", "z"].iter().any(|a| node.attribute(*a).is_some()) {
                return Err(error_at(
                    node,
                    format!(
                        "{}: give either `value` or `x`/`y`/`z`, not both",
                        describe(node)
                    ),
                ));
            }
            return self.triple(node, "value");
        }
        let mut v = [default; 3];
        for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
            if node.attribute(axis).is_some() {
                v[i] = self.number(node, axis)?;
            }
        }
        Ok(v)
    }

    /// One number (repeated) or three in an attribute.
    fn triple(&self, node: Node, attr: &str) -> Result<[f64; 3], SceneError> {
        match self.numbers(node, attr)?[..] {
            [v] => Ok([v; 3]),
            [x, y, z] => Ok([x, y, z]),
            _ => Err(error_at(
                node,
                format!(
                    "{}: `{attr}` must hold one or three numbers",
                    describe(node)
                ),
            )),
        }
    }

    fn value(&self, node: Node) -> Result<Value, SceneError> {
        let tag = node.tag_name().name();
        if tag != "transform" {
            if let Some(child) = node.children().find(|c| c.is_element()) {
                return Err(error_at(
                    child,
                    format!(
                        "{}: unexpected element {} inside a value",
                        describe(node),
                        describe(child)
                    ),
                ));
            }
            check_no_text(node)?;
        }
        match tag {
            "float" => {
                check_attributes(node, &["name", "value"])?;
                Ok(Value::Float(self.number(node, "value")?))
            }
            "integer" => {
                check_attributes(node, &["name", "value"])?;
                let text = self.required_attr(node, "value")?;
                text.trim().parse::<i64>().map(Value::Integer).map_err(|_| {
                    error_at(
                        node,
                        format!("{}: value=\"{text}\" is not an integer", describe(node)),
                    )
                })
            }
            "boolean" => {
                check_attributes(node, &["name", "value"])?;
                let text = self.required_attr(node, "value")?;
                match text.trim().to_ascii_lowercase().as_str() {
                    "true" => Ok(Value::Boolean(true)),
                    "false" => Ok(Value::Boolean(false)),
                    _ => Err(error_at(
                        node,
                        format!(
                            "{}: value=\"{text}\" is not `true` or `false`",
                            describe(node)
                        ),
                    )),
                }
            }
            "string" => {
                check_attributes(node, &["name", "value"])?;
                Ok(Value::Text(self.required_attr(node, "value")?))
            }
            "rgb" => {
                check_attributes(node, &["name", "value"])?;
                match self.numbers(node, "value")?[..] {
                    [v] => Ok(Value::Rgb(ColorValue::Grey(v))),
                    [r, g, b] => Ok(Value::Rgb(ColorValue::Rgb([r, g, b]))),
                    _ => Err(error_at(
                        node,
                        format!("{}: `value` must hold one or three numbers", describe(node)),
                    )),
                }
            }
            "spectrum" => {
                let uniform_only = || {
                    error_at(
                        node,
                        format!(
                            "{}: only a spectrum with one uniform value (value=\"0.5\") is \
                             supported",
                            describe(node)
                        ),
                    )
                };
                if node.attribute("filename").is_some() {
                    return Err(uniform_only());
                }
                check_attributes(node, &["name", "value"])?;
                if self.required_attr(node, "value")?.contains(':') {
                    return Err(uniform_only());
                }
                match self.numbers(node, "value")?[..] {
                    [v] => Ok(Value::Spectrum(v)),
                    _ => Err(uniform_only()),
                }
            }
            "point" | "vector" => {
                check_attributes(node, &["name", "x", "y", "z", "value"])?;
                let v = self.xyz(node, 0.0)?;
                Ok(if tag == "point" {
                    Value::Point(v)
                } else {
                    Value::Vector(v)
                })
            }
            "transform" => {
                check_attributes(node, &["name"])?;
                Ok(Value::Transform(self.transform_steps(node)?))
            }
            _ => unreachable!("value() is called for VALUE_TAGS only"),
        }
    }

    /// The children of a `<transform>`, in document order.
    fn transform_steps(&self, node: Node) -> Result<Vec<TransformStep>, SceneError> {
        check_no_text(node)?;
        let mut steps = Vec::new();
        for step in elements(node) {
            check_no_text(step)?;
            if let Some(child) = elements(step).next() {
                return Err(error_at(
                    child,
                    format!(
                        "<{}>: unexpected element {}",
                        step.tag_name().name(),
                        describe(child)
                    ),
                ));
            }
            steps.push(match step.tag_name().name() {
                "translate" => {
                    check_attributes(step, &["x", "y", "z", "value"])?;
                    TransformStep::Translate(self.xyz(step, 0.0)?)
                }
                "scale" => {
                    check_attributes(step, &["x", "y", "z", "value"])?;
                    TransformStep::Scale(self.xyz(step, 1.0)?)
                }
                "rotate" => {
                    check_attributes(step, &["x", "y", "z", "value", "angle"])?;
                    let axis = self.xyz(step, 0.0)?;
                    if axis == [0.0; 3] {
                        return Err(error_at(step, "<rotate>: the axis is zero"));
                    }
                    TransformStep::Rotate {
                        axis,
                        angle_deg: self.number(step, "angle")?,
                    }
                }
                "matrix" => {
                    check_attributes(step, &["value"])?;
                    let v = self.numbers(step, "value")?;
                    if v.len() != 16 {
                        return Err(error_at(
                            step,
                            format!(
                                "<matrix>: `value` must hold 16 numbers (a row-major 4x4 \
                                 matrix), not {}",
                                v.len()
                            ),
                        ));
                    }
                    let row = |r: usize| [v[4 * r], v[4 * r + 1], v[4 * r + 2], v[4 * r + 3]];
                    let m = [row(0), row(1), row(2), row(3)];
                    if m[3] != [0.0, 0.0, 0.0, 1.0] {
                        return Err(error_at(
                            step,
                            format!(
                                "<matrix>: the last row is {:?}; only affine matrices (last \
                                 row 0 0 0 1) are supported",
                                m[3]
                            ),
                        ));
                    }
                    TransformStep::Matrix(m)
                }
                "lookat" => {
                    check_attributes(step, &["origin", "target", "up"])?;
                    let origin = self.triple(step, "origin")?;
                    let target = self.triple(step, "target")?;
                    let up = self.triple(step, "up")?;
                    let dir = DVec3::from(target) - DVec3::from(origin);
                    if dir.length_squared() == 0.0 {
                        return Err(error_at(step, "<lookat>: `origin` and `target` coincide"));
                    }
                    if DVec3::from(up).cross(dir).length_squared() == 0.0 {
                        return Err(error_at(
                            step,
                            "<lookat>: `up` is zero or parallel to the view direction",
                        ));
                    }
                    TransformStep::LookAt { origin, target, up }
                }
                _ => {
                    return Err(error_at(
                        step,
                        format!(
                            "unknown element {} in a <transform> (supported: translate, \
                             scale, rotate, matrix, lookat)",
                            describe(step)
                        ),
                    ))
                }
            });
        }
        Ok(steps)
    }

    /// Read a plugin element: its `type`, its properties (each must be in `known`) and
    /// its nested objects.
    fn plugin(
        &self,
        node: Node<'a, 'i>,
        attributes: &[&str],
        known: &[&str],
    ) -> Result<Plugin<'a, 'i>, SceneError> {
        check_attributes(node, attributes)?;
        check_no_text(node)?;
        let what = describe(node);
        let mut properties: Vec<Property> = Vec::new();
        let mut children = Vec::new();
        for child in elements(node) {
            let tag = child.tag_name().name();
            if VALUE_TAGS.contains(&tag) {
                let name = self.required_attr(child, "name")?;
                if !known.contains(&name.as_str()) {
                    let known = if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    };
                    return Err(error_at(
                        child,
                        format!(
                            "{what} has no property `{name}` (in {}); supported: {known}",
                            describe(child)
                        ),
                    ));
                }
                if let Some(first) = properties.iter().find(|p| p.name == name) {
                    return Err(error_at(
                        child,
                        format!(
                            "{what}: property `{name}` is given twice (first on line {})",
                            line_of(first.node)
                        ),
                    ));
                }
                let value = self.value(child)?;
                properties.push(Property {
                    name,
                    value,
                    node: child,
                });
            } else if OBJECT_TAGS.contains(&tag) {
                children.push(child);
            } else {
                return Err(error_at(
                    child,
                    format!("unknown element {} in {what}", describe(child)),
                ));
            }
        }
        Ok(Plugin {
            node,
            what,
            properties,
            children,
        })
    }

    fn plugin_type(&self, node: Node) -> Result<String, SceneError> {
        self.required_attr(node, "type")
    }

    fn unsupported_type(node: Node, ty: &str, supported: &str) -> SceneError {
        error_at(
            node,
            format!(
                "{}: unsupported {} type `{ty}` (supported: {supported})",
                describe(node),
                node.tag_name().name()
            ),
        )
    }

    // ---------------------------------------------------------------------------------
    // Integrator, sensor, film, sampler

    fn integrator(&self, node: Node<'a, 'i>) -> Result<IntegratorDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        let make: fn(PathSettings) -> IntegratorDescription = match ty.as_str() {
            "path" => IntegratorDescription::Path,
            "volpath" => IntegratorDescription::Volpath,
            "volpathmis" => IntegratorDescription::Volpathmis,
            _ => {
                return Err(Self::unsupported_type(
                    node,
                    &ty,
                    "path, volpath, volpathmis",
                ))
            }
        };
        let p = self.plugin(
            node,
            &["type", "id"],
            &["max_depth", "rr_depth", "hide_emitters"],
        )?;
        p.no_children()?;
        let max_depth = p.integer("max_depth")?.unwrap_or(-1);
        if !(-1..=i32::MAX as i64).contains(&max_depth) {
            return Err(p.error(
                "max_depth",
                format!("max_depth = {max_depth}: must be -1 (unbounded) or >= 0"),
            ));
        }
        let rr_depth = p.integer("rr_depth")?.unwrap_or(5);
        if !(1..=u32::MAX as i64).contains(&rr_depth) {
            return Err(p.error("rr_depth", format!("rr_depth = {rr_depth}: must be > 0")));
        }
        Ok(make(PathSettings {
            max_depth: max_depth as i32,
            rr_depth: rr_depth as u32,
            hide_emitters: p.boolean("hide_emitters")?.unwrap_or(false),
            sampling: LightSampling::Mis,
            equiangular: false,
            refracted_nee: true,
        }))
    }

    fn sensor(
        &mut self,
        node: Node<'a, 'i>,
    ) -> Result<(CameraDescription, SamplerDescription), SceneError> {
        let ty = self.plugin_type(node)?;
        if ty != "perspective" {
            return Err(Self::unsupported_type(node, &ty, "perspective"));
        }
        let p = self.plugin(
            node,
            &["type", "id"],
            &[
                "fov",
                "fov_axis",
                "focal_length",
                "near_clip",
                "far_clip",
                "to_world",
            ],
        )?;
        // The clip planes only hide geometry nearer than near_clip or farther than
        // far_clip; for a scene within that range (what they are set for) the image is
        // the same, so they are read (to check their type) and dropped.
        p.float("near_clip")?;
        p.float("far_clip")?;

        let (fov_deg, fov_axis) = match p.float("fov")? {
            Some(fov) => {
                if p.has("focal_length") {
                    return Err(p.error(
                        "focal_length",
                        "give either `fov` or `focal_length`, not both",
                    ));
                }
                if !(fov > 0.0 && fov < 180.0) {
                    return Err(p.error("fov", format!("fov = {fov}: must be in (0, 180) degrees")));
                }
                let axis = p
                    .string("fov_axis")?
                    .unwrap_or_else(|| "x".into())
                    .to_ascii_lowercase();
                if !["x", "y", "diagonal", "smaller", "larger"].contains(&axis.as_str()) {
                    return Err(p.error(
                        "fov_axis",
                        format!("fov_axis = \"{axis}\": must be x, y, diagonal, smaller or larger"),
                    ));
                }
                (fov, axis)
            }
            None => {
                if p.has("fov_axis") {
                    return Err(p.error(
                        "fov_axis",
                        "`fov_axis` applies only with `fov` (a focal length gives the \
                         diagonal field of view)",
                    ));
                }
                // Mitsuba's focal length is that of a lens on 35 mm film (36 x 24 mm),
                // converted to the field of view across the film's diagonal.
                let text = p.string("focal_length")?.unwrap_or_else(|| "50mm".into());
                let mm = parse_number(text.strip_suffix("mm").unwrap_or(&text))
                    .filter(|f| *f > 0.0)
                    .ok_or_else(|| {
                        p.error(
                            "focal_length",
                            format!("focal_length = \"{text}\": expected e.g. \"50mm\""),
                        )
                    })?;
                let diagonal_mm = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt();
                let fov = 2.0 * (diagonal_mm / (2.0 * mm)).atan().to_degrees();
                (fov, "diagonal".to_string())
            }
        };

        let (eye, look_at, up) = match p.transform("to_world")? {
            None => ([0.0; 3], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            Some(steps) => match steps[..] {
                [TransformStep::LookAt { origin, target, up }] => (origin, target, up),
                _ => camera_frame(&steps).map_err(|m| p.error("to_world", m))?,
            },
        };

        let mut film = None;
        let mut sampler = None;
        for &child in &p.children {
            match child.tag_name().name() {
                "film" if film.is_none() => film = Some(self.film(child)?),
                "sampler" if sampler.is_none() => sampler = Some(self.sampler(child)?),
                "film" | "sampler" => {
                    return Err(error_at(
                        child,
                        format!("{}: a second {}", p.what, describe(child)),
                    ))
                }
                _ => return Err(p.unexpected_child(child)),
            }
        }
        let (width, height) = match film {
            Some(size) => size,
            None => {
                self.warnings.push(format!(
                    "line {}: the sensor has no <film>: Mitsuba's default is a 768x576 \
                     hdrfilm with a gaussian reconstruction filter; imported at 768x576 with \
                     our box filter",
                    line_of(node)
                ));
                (768, 576)
            }
        };
        let camera = CameraDescription::Perspective {
            eye,
            look_at,
            up,
            fov_deg,
            fov_axis,
            width,
            height,
            aperture_radius: 0.0,
            focus_distance: None,
            medium: None,
        };
        let sampler = sampler.unwrap_or(SamplerDescription {
            kind: SamplerKind::Independent,
            spp: 4,
            seed: 0,
        });
        Ok((camera, sampler))
    }

    fn film(&mut self, node: Node<'a, 'i>) -> Result<(u32, u32), SceneError> {
        let ty = self.plugin_type(node)?;
        if ty != "hdrfilm" {
            return Err(Self::unsupported_type(node, &ty, "hdrfilm"));
        }
        let p = self.plugin(
            node,
            &["type", "id", "name"],
            &[
                "width",
                "height",
                "pixel_format",
                "component_format",
                "file_format",
            ],
        )?;
        // How the image file is stored does not change the image.
        for name in ["pixel_format", "component_format", "file_format"] {
            p.string(name)?;
        }
        let mut size = [768u32, 576];
        for (i, name) in ["width", "height"].into_iter().enumerate() {
            if let Some(v) = p.integer(name)? {
                size[i] = u32::try_from(v)
                    .ok()
                    .filter(|v| *v > 0)
                    .ok_or_else(|| p.error(name, format!("{name} = {v}: must be > 0")))?;
            }
        }
        let mut filter = None;
        for &child in &p.children {
            if !child.has_tag_name("rfilter") {
                return Err(p.unexpected_child(child));
            }
            if filter.is_some() {
                return Err(error_at(child, format!("{}: a second <rfilter>", p.what)));
            }
            let ty = self.plugin_type(child)?;
            if ty != "box" {
                return Err(error_at(
                    child,
                    format!(
                        "{}: unsupported rfilter type `{ty}`: only `box` (our pixel filter) is \
                         supported",
                        describe(child)
                    ),
                ));
            }
            self.plugin(child, &["type", "id", "name"], &[])?
                .no_children()?;
            filter = Some(child);
        }
        if filter.is_none() {
            self.warnings.push(format!(
                "line {}: the film has no <rfilter>: Mitsuba would use a gaussian \
                 reconstruction filter; imported with our box filter (a slightly sharper \
                 image)",
                line_of(node)
            ));
        }
        Ok((size[0], size[1]))
    }

    fn sampler(&self, node: Node<'a, 'i>) -> Result<SamplerDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        const TYPES: [&str; 5] = [
            "independent",
            "stratified",
            "multijitter",
            "orthogonal",
            "ldsampler",
        ];
        if !TYPES.contains(&ty.as_str()) {
            return Err(Self::unsupported_type(node, &ty, &TYPES.join(", ")));
        }
        let p = self.plugin(node, &["type", "id", "name"], &["sample_count", "seed"])?;
        p.no_children()?;
        let spp = match p.integer("sample_count")? {
            None => 4,
            Some(v) => u32::try_from(v).ok().filter(|v| *v > 0).ok_or_else(|| {
                p.error("sample_count", format!("sample_count = {v}: must be > 0"))
            })?,
        };
        let seed = match p.integer("seed")? {
            None => 0,
            Some(v) => u64::try_from(v)
                .map_err(|_| p.error("seed", format!("seed = {v}: must be >= 0")))?,
        };
        // Our one stratified sampler stands for Mitsuba's four.
        let kind = if ty == "independent" {
            SamplerKind::Independent
        } else {
            SamplerKind::Sobol
        };
        Ok(SamplerDescription { kind, spp, seed })
    }

    // ---------------------------------------------------------------------------------
    // Materials

    /// The material with this id, converting it the first time (the element may come
    /// later in the file). `at` is the element that asks, for the error.
    fn material_by_id(&mut self, id: &str, at: Node) -> Result<MaterialDescription, SceneError> {
        if let Some(m) = self.materials.get(id) {
            return Ok(m.clone());
        }
        let node = self.object_by_id(id, at, "bsdf")?;
        if !self.converting.insert(id.to_string()) {
            return Err(error_at(
                at,
                format!("{}: bsdf `{id}` contains itself", describe(at)),
            ));
        }
        let material = self.bsdf(node)?;
        self.converting.remove(id);
        self.materials.insert(id.to_string(), material.clone());
        Ok(material)
    }

    /// The element with this id, which must be a `tag`.
    fn object_by_id(&self, id: &str, at: Node, tag: &str) -> Result<Node<'a, 'i>, SceneError> {
        let Some(&node) = self.ids.get(id) else {
            return Err(error_at(
                at,
                format!("{}: no object has id `{id}`", describe(at)),
            ));
        };
        if !node.has_tag_name(tag) {
            return Err(error_at(
                at,
                format!(
                    "{}: `{id}` is {} (line {}), not a <{tag}>",
                    describe(at),
                    describe(node),
                    line_of(node)
                ),
            ));
        }
        Ok(node)
    }

    fn bsdf(&mut self, node: Node<'a, 'i>) -> Result<MaterialDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        const ATTRIBUTES: &[&str] = &["type", "id", "name"];
        const ROUGHNESS: [&str; 5] = [
            "alpha",
            "alpha_u",
            "alpha_v",
            "distribution",
            "sample_visible",
        ];
        let known: Vec<&str> = match ty.as_str() {
            "diffuse" => vec!["reflectance"],
            "twosided" | "null" => vec![],
            "dielectric" => vec!["int_ior", "ext_ior"],
            "roughdielectric" => [&["int_ior", "ext_ior"][..], &ROUGHNESS].concat(),
            "conductor" => vec!["material", "eta", "k"],
            "roughconductor" => [&["material", "eta", "k"][..], &ROUGHNESS].concat(),
            _ => {
                return Err(Self::unsupported_type(
                    node,
                    &ty,
                    "diffuse, twosided, dielectric, roughdielectric, conductor, \
                     roughconductor, null",
                ))
            }
        };
        let p = self.plugin(node, ATTRIBUTES, &known)?;
        Ok(match ty.as_str() {
            "diffuse" => {
                p.no_children()?;
                MaterialDescription::Diffuse {
                    reflectance: p.color("reflectance")?.unwrap_or(ColorValue::Grey(0.5)),
                }
            }
            "twosided" => {
                let inner = match p.children[..] {
                    [child] => child,
                    [] => return Err(p.error("", "needs one nested <bsdf> (or <ref>)")),
                    [_, second, ..] => {
                        return Err(error_at(
                            second,
                            format!(
                                "{}: a second nested bsdf: different materials on the two \
                                 sides are not supported",
                                p.what
                            ),
                        ))
                    }
                };
                let material = match inner.tag_name().name() {
                    "bsdf" => match self.attr(inner, "id")? {
                        Some(id) => self.material_by_id(&id, inner)?,
                        None => self.bsdf(inner)?,
                    },
                    "ref" => {
                        check_attributes(inner, &["id", "name"])?;
                        let id = self.required_attr(inner, "id")?;
                        self.material_by_id(&id, inner)?
                    }
                    _ => return Err(p.unexpected_child(inner)),
                };
                MaterialDescription::Twosided {
                    material: Box::new(material),
                }
            }
            "dielectric" => {
                p.no_children()?;
                let (int_ior, ext_ior) = iors(&p)?;
                MaterialDescription::Dielectric { int_ior, ext_ior }
            }
            "roughdielectric" => {
                p.no_children()?;
                let (int_ior, ext_ior) = iors(&p)?;
                let (alpha, distribution) = roughness(&p)?;
                MaterialDescription::RoughDielectric {
                    alpha,
                    distribution,
                    int_ior,
                    ext_ior,
                    compensate: false,
                }
            }
            "conductor" => {
                p.no_children()?;
                MaterialDescription::Conductor {
                    index: conductor_index(&p)?,
                }
            }
            "roughconductor" => {
                p.no_children()?;
                let index = conductor_index(&p)?;
                let (alpha, distribution) = roughness(&p)?;
                MaterialDescription::RoughConductor {
                    alpha,
                    distribution,
                    index,
                    compensate: false,
                }
            }
            "null" => {
                p.no_children()?;
                MaterialDescription::Null
            }
            _ => unreachable!("the type was checked above"),
        })
    }

    /// A fresh name for a generated material or medium.
    fn fresh_name(&mut self, base: &str) -> String {
        let mut name = base.to_string();
        let mut k = 2;
        while self.taken.contains(&name) {
            name = format!("{base}_{k}");
            k += 1;
        }
        self.taken.insert(name.clone());
        name
    }

    /// The name of the material of a `<bsdf>` nested in shape `index`.
    fn nested_material(&mut self, node: Node<'a, 'i>, index: usize) -> Result<String, SceneError> {
        if let Some(id) = self.attr(node, "id")? {
            self.material_by_id(&id, node)?;
            return Ok(id);
        }
        let material = self.bsdf(node)?;
        let name = self.fresh_name(&format!("shape{index}_bsdf"));
        self.materials.insert(name.clone(), material);
        Ok(name)
    }

    /// Mitsuba's material for a shape without a bsdf: diffuse, reflectance 0.5.
    fn default_material(&mut self) -> String {
        if let Some(name) = &self.default_material {
            return name.clone();
        }
        let name = self.fresh_name("default_diffuse");
        self.materials.insert(
            name.clone(),
            MaterialDescription::Diffuse {
                reflectance: ColorValue::Grey(0.5),
            },
        );
        self.default_material = Some(name.clone());
        name
    }

    // ---------------------------------------------------------------------------------
    // Media

    fn medium_by_id(&mut self, id: &str, at: Node) -> Result<(), SceneError> {
        if self.media.contains_key(id) {
            return Ok(());
        }
        let node = self.object_by_id(id, at, "medium")?;
        let medium = self.medium(node)?;
        self.media.insert(id.to_string(), medium);
        Ok(())
    }

    fn medium(&mut self, node: Node<'a, 'i>) -> Result<MediumDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        match ty.as_str() {
            "homogeneous" => self.homogeneous(node),
            "heterogeneous" => self.heterogeneous(node),
            _ => Err(Self::unsupported_type(
                node,
                &ty,
                "homogeneous, heterogeneous",
            )),
        }
    }

    fn homogeneous(&mut self, node: Node<'a, 'i>) -> Result<MediumDescription, SceneError> {
        let p = self.plugin(
            node,
            &["type", "id", "name"],
            &["sigma_t", "albedo", "scale"],
        )?;
        let mut phase = None;
        for &child in &p.children {
            if !child.has_tag_name("phase") {
                return Err(p.unexpected_child(child));
            }
            self.set_phase(&p, child, &mut phase)?;
        }
        Ok(MediumDescription::Homogeneous {
            sigma_t: p.color("sigma_t")?.unwrap_or(ColorValue::Grey(1.0)),
            albedo: p.color("albedo")?.unwrap_or(ColorValue::Grey(0.75)),
            scale: p.float("scale")?.unwrap_or(1.0),
            phase: phase.unwrap_or(PhaseDescription::Isotropic),
        })
    }

    /// Read a nested `<phase>` into `phase`, rejecting a second one.
    fn set_phase(
        &self,
        p: &Plugin<'a, 'i>,
        child: Node<'a, 'i>,
        phase: &mut Option<PhaseDescription>,
    ) -> Result<(), SceneError> {
        if phase.is_some() {
            return Err(error_at(child, format!("{}: a second <phase>", p.what)));
        }
        *phase = Some(self.phase(child)?);
        Ok(())
    }

    /// Mitsuba's `heterogeneous` medium with a `gridvolume` extinction: our `grid`, the
    /// `.vol` file's samples as the density at `sigma_t` 1 (times `scale`), in the box
    /// the volume's `to_world` makes of the unit cube.
    fn heterogeneous(&mut self, node: Node<'a, 'i>) -> Result<MediumDescription, SceneError> {
        let p = self.plugin(
            node,
            &["type", "id", "name"],
            &["sigma_t", "albedo", "scale"],
        )?;
        let mut phase = None;
        let mut sigma_t: Option<Node> = None;
        let mut albedo: Option<Node> = None;
        for &child in &p.children {
            match child.tag_name().name() {
                "phase" => self.set_phase(&p, child, &mut phase)?,
                "volume" => {
                    let name = self.required_attr(child, "name")?;
                    let slot = match name.as_str() {
                        "sigma_t" => &mut sigma_t,
                        "albedo" => &mut albedo,
                        _ => {
                            return Err(error_at(
                                child,
                                format!(
                                    "{} has no volume property `{name}` (in {}); supported: \
                                     sigma_t, albedo",
                                    p.what,
                                    describe(child)
                                ),
                            ))
                        }
                    };
                    if let Some(first) = p.get(&name).map(|q| q.node).or(*slot) {
                        return Err(error_at(
                            child,
                            format!(
                                "{}: property `{name}` is given twice (first on line {})",
                                p.what,
                                line_of(first)
                            ),
                        ));
                    }
                    *slot = Some(child);
                }
                _ => return Err(p.unexpected_child(child)),
            }
        }
        if p.has("sigma_t") {
            return Err(p.error(
                "sigma_t",
                "a constant `sigma_t` in a heterogeneous medium is a Mitsuba constvolume, \
                 which confines the medium to its bounding box (the unit cube); give a \
                 <volume name=\"sigma_t\" type=\"gridvolume\">, or use a homogeneous medium",
            ));
        }
        let Some(sigma_t) = sigma_t else {
            return Err(p.error(
                "",
                "missing <volume name=\"sigma_t\" type=\"gridvolume\"> (the density grid; \
                 Mitsuba's default, a constant 1, would fill only the unit cube)",
            ));
        };
        let (path, min, max) = self.grid_volume(sigma_t)?;
        let albedo = match albedo {
            Some(volume) => self.constant_volume(volume)?,
            None => p.color("albedo")?.unwrap_or(ColorValue::Grey(0.75)),
        };
        Ok(MediumDescription::Grid {
            min,
            max,
            density: VolumeData::File { path },
            sigma_t: ColorValue::Grey(1.0),
            albedo,
            scale: p.float("scale")?.unwrap_or(1.0),
            phase: phase.unwrap_or(PhaseDescription::Isotropic),
        })
    }

    /// A `gridvolume`: its file (as written, relative to the scene file) and the box its
    /// `to_world` makes of the unit cube (Mitsuba ignores the box in the `.vol` header
    /// unless `use_grid_bbox` is set).
    #[allow(clippy::type_complexity)]
    fn grid_volume(&self, node: Node<'a, 'i>) -> Result<(String, [f64; 3], [f64; 3]), SceneError> {
        let ty = self.plugin_type(node)?;
        if ty != "gridvolume" {
            return Err(Self::unsupported_type(node, &ty, "gridvolume"));
        }
        let v = self.plugin(
            node,
            &["type", "id", "name"],
            &[
                "filename",
                "to_world",
                "filter_type",
                "wrap_mode",
                "use_grid_bbox",
                "raw",
                "accel",
            ],
        )?;
        v.no_children()?;
        let path = v
            .string("filename")?
            .filter(|f| !f.trim().is_empty())
            .ok_or_else(|| v.error("filename", "missing property `filename` (the .vol file)"))?;
        match v.string("filter_type")?.as_deref() {
            None | Some("trilinear") => {}
            Some(other) => {
                return Err(v.error(
                    "filter_type",
                    format!(
                        "filter_type = \"{other}\": only `trilinear` (Mitsuba's default) is \
                         supported; our grid always interpolates trilinearly"
                    ),
                ))
            }
        }
        match v.string("wrap_mode")?.as_deref() {
            None | Some("clamp") => {}
            Some(other) => {
                return Err(v.error(
                    "wrap_mode",
                    format!(
                        "wrap_mode = \"{other}\": only `clamp` (Mitsuba's default) is \
                         supported; our grid clamps at its faces"
                    ),
                ))
            }
        }
        if v.boolean("use_grid_bbox")? == Some(true) {
            return Err(v.error(
                "use_grid_bbox",
                "use_grid_bbox = true places the grid by the box in the .vol header, which \
                 the importer does not read; place it by `to_world` (translate and scale of \
                 the unit cube) instead",
            ));
        }
        // `raw` changes only the spectral upsampling of three-channel data (a density
        // grid has one channel), `accel` only the precision of CUDA texture lookups.
        v.boolean("raw")?;
        v.boolean("accel")?;
        let (min, max) = match v.transform("to_world")? {
            None => ([0.0; 3], [1.0; 3]),
            Some(steps) => grid_box(&steps).map_err(|m| v.error("to_world", m))?,
        };
        Ok((path, min, max))
    }

    /// A `constvolume`'s `value` (Mitsuba's default 1): a constant albedo.
    fn constant_volume(&self, node: Node<'a, 'i>) -> Result<ColorValue, SceneError> {
        let ty = self.plugin_type(node)?;
        match ty.as_str() {
            "constvolume" => {}
            "gridvolume" => {
                return Err(error_at(
                    node,
                    format!(
                        "{}: an albedo that varies over a grid is not supported: our grid \
                         medium has one albedo (give a <float>, <rgb> or <spectrum> albedo)",
                        describe(node)
                    ),
                ))
            }
            _ => return Err(Self::unsupported_type(node, &ty, "constvolume")),
        }
        let v = self.plugin(node, &["type", "id", "name"], &["value", "to_world"])?;
        v.no_children()?;
        // A constant is the same wherever the volume is placed.
        v.transform("to_world")?;
        Ok(v.color("value")?.unwrap_or(ColorValue::Grey(1.0)))
    }

    fn phase(&self, node: Node<'a, 'i>) -> Result<PhaseDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        match ty.as_str() {
            "isotropic" => {
                self.plugin(node, &["type", "id", "name"], &[])?
                    .no_children()?;
                Ok(PhaseDescription::Isotropic)
            }
            "hg" => {
                let p = self.plugin(node, &["type", "id", "name"], &["g"])?;
                p.no_children()?;
                let g = p.float("g")?.unwrap_or(0.8);
                if !(g > -1.0 && g < 1.0) {
                    return Err(p.error("g", format!("g = {g}: must be in (-1, 1)")));
                }
                Ok(PhaseDescription::Hg { g })
            }
            _ => Err(Self::unsupported_type(node, &ty, "isotropic, hg")),
        }
    }

    /// The name of a medium nested in shape `index` on `side`.
    fn nested_medium(
        &mut self,
        node: Node<'a, 'i>,
        index: usize,
        side: Side,
    ) -> Result<String, SceneError> {
        if let Some(id) = self.attr(node, "id")? {
            self.medium_by_id(&id, node)?;
            return Ok(id);
        }
        let medium = self.medium(node)?;
        let side = match side {
            Side::Interior => "interior",
            Side::Exterior => "exterior",
        };
        let name = self.fresh_name(&format!("shape{index}_{side}"));
        self.media.insert(name.clone(), medium);
        Ok(name)
    }

    // ---------------------------------------------------------------------------------
    // Shapes and lights

    fn shape(&mut self, node: Node<'a, 'i>) -> Result<ShapeDescription, SceneError> {
        let index = self.shapes.len();
        let ty = self.plugin_type(node)?;
        let known: &[&str] = match ty.as_str() {
            "obj" => &["filename", "face_normals", "flip_normals", "to_world"],
            "sphere" => &["center", "radius", "flip_normals", "to_world"],
            "rectangle" | "cube" => &["flip_normals", "to_world"],
            _ => {
                return Err(Self::unsupported_type(
                    node,
                    &ty,
                    "obj, sphere, rectangle, cube",
                ))
            }
        };
        let p = self.plugin(node, &["type", "id"], known)?;
        let mut common = ShapeCommon {
            transform: p.transform("to_world")?.unwrap_or_default(),
            flip_normals: p.boolean("flip_normals")?.unwrap_or(false),
            ..ShapeCommon::default()
        };
        for &child in &p.children {
            let tag = child.tag_name().name();
            match tag {
                "bsdf" => {
                    if common.material.is_some() {
                        return Err(error_at(child, format!("{}: a second bsdf", p.what)));
                    }
                    check_attributes(child, &["type", "id", "name"])?;
                    common.material = Some(self.nested_material(child, index)?);
                }
                "medium" => {
                    let side = self.side(child)?;
                    let name = self.nested_medium(child, index, side)?;
                    set_medium(&mut common, side, name, child, &p.what)?;
                }
                "ref" => {
                    check_attributes(child, &["id", "name"])?;
                    let id = self.required_attr(child, "id")?;
                    let Some(&target) = self.ids.get(&id) else {
                        return Err(error_at(
                            child,
                            format!("{}: no object has id `{id}`", describe(child)),
                        ));
                    };
                    match target.tag_name().name() {
                        "bsdf" => {
                            if common.material.is_some() {
                                return Err(error_at(child, format!("{}: a second bsdf", p.what)));
                            }
                            self.material_by_id(&id, child)?;
                            common.material = Some(id);
                        }
                        "medium" => {
                            let side = self.side(child)?;
                            self.medium_by_id(&id, child)?;
                            set_medium(&mut common, side, id, child, &p.what)?;
                        }
                        _ => {
                            return Err(error_at(
                                child,
                                format!(
                                    "{}: `{id}` is {} (line {}); a shape can refer only to a \
                                     bsdf or a medium",
                                    describe(child),
                                    describe(target),
                                    line_of(target)
                                ),
                            ))
                        }
                    }
                }
                "emitter" => {
                    if common.emitter.is_some() {
                        return Err(error_at(child, format!("{}: a second emitter", p.what)));
                    }
                    common.emitter = Some(self.area_emitter(child)?);
                }
                _ => return Err(p.unexpected_child(child)),
            }
        }
        if common.material.is_none() {
            common.material = Some(self.default_material());
        }
        Ok(match ty.as_str() {
            "obj" => {
                let path = p
                    .string("filename")?
                    .ok_or_else(|| p.error("", "missing property `filename`"))?;
                ShapeDescription::Obj {
                    path: PathBuf::from(path),
                    face_normals: p.boolean("face_normals")?.unwrap_or(false),
                    common,
                }
            }
            "sphere" => ShapeDescription::Sphere {
                center: p.vector("center")?.unwrap_or([0.0; 3]),
                radius: p.float("radius")?.unwrap_or(1.0),
                common,
            },
            "rectangle" => ShapeDescription::Rectangle { common },
            "cube" => ShapeDescription::Cube { common },
            _ => unreachable!("the type was checked above"),
        })
    }

    /// `name="interior"` or `name="exterior"` of a medium in a shape.
    fn side(&self, node: Node) -> Result<Side, SceneError> {
        match self.attr(node, "name")?.as_deref() {
            Some("interior") => Ok(Side::Interior),
            Some("exterior") => Ok(Side::Exterior),
            _ => Err(error_at(
                node,
                format!(
                    "{}: a medium in a shape needs name=\"interior\" or name=\"exterior\"",
                    describe(node)
                ),
            )),
        }
    }

    fn area_emitter(&self, node: Node<'a, 'i>) -> Result<EmitterDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        if ty != "area" {
            return Err(Self::unsupported_type(node, &ty, "area (inside a shape)"));
        }
        let p = self.plugin(node, &["type", "id", "name"], &["radiance"])?;
        p.no_children()?;
        Ok(EmitterDescription::Area {
            radiance: p.color("radiance")?.unwrap_or(ColorValue::Grey(1.0)),
            two_sided: false,
        })
    }

    fn light(&self, node: Node<'a, 'i>) -> Result<LightDescription, SceneError> {
        let ty = self.plugin_type(node)?;
        let known: &[&str] = match ty.as_str() {
            "constant" => &["radiance"],
            "point" => &["position", "intensity", "to_world"],
            "directional" => &["direction", "irradiance", "to_world"],
            "area" => {
                return Err(error_at(
                    node,
                    format!(
                        "{}: an area emitter belongs inside a <shape>",
                        describe(node)
                    ),
                ))
            }
            _ => {
                return Err(Self::unsupported_type(
                    node,
                    &ty,
                    "constant, point, directional (and area inside a shape)",
                ))
            }
        };
        let p = self.plugin(node, &["type", "id"], known)?;
        p.no_children()?;
        let one = ColorValue::Grey(1.0);
        let placement = |name: &str| -> Result<Option<DMat4>, SceneError> {
            let Some(steps) = p.transform("to_world")? else {
                return Ok(None);
            };
            if p.has(name) {
                return Err(p.error(
                    name,
                    format!("give either `{name}` or `to_world`, not both"),
                ));
            }
            Ok(Some(compose(&steps)))
        };
        Ok(match ty.as_str() {
            "constant" => LightDescription::Constant {
                radiance: p.color("radiance")?.unwrap_or(one),
            },
            "point" => {
                let position = match placement("position")? {
                    Some(m) => m.transform_point3(DVec3::ZERO).to_array(),
                    None => p.vector("position")?.unwrap_or([0.0; 3]),
                };
                LightDescription::Point {
                    position,
                    intensity: p.color("intensity")?.unwrap_or(one),
                }
            }
            "directional" => {
                let direction = match placement("direction")? {
                    Some(m) => {
                        let d = m.transform_vector3(DVec3::Z);
                        if d.length_squared() == 0.0 {
                            return Err(p.error("to_world", "`to_world` maps +z to zero"));
                        }
                        d.normalize().to_array()
                    }
                    None => p.vector("direction")?.unwrap_or([0.0, 0.0, 1.0]),
                };
                LightDescription::Directional {
                    direction,
                    irradiance: p.color("irradiance")?.unwrap_or(one),
                }
            }
            _ => unreachable!("the type was checked above"),
        })
    }
}

fn set_medium(
    common: &mut ShapeCommon,
    side: Side,
    name: String,
    node: Node,
    what: &str,
) -> Result<(), SceneError> {
    let slot = match side {
        Side::Interior => &mut common.interior,
        Side::Exterior => &mut common.exterior,
    };
    if slot.is_some() {
        return Err(error_at(
            node,
            format!("{what}: a second {} medium", describe(node)),
        ));
    }
    *slot = Some(name);
    Ok(())
}

/// `int_ior` and `ext_ior` of a dielectric: numbers or names in [`NAMED_IORS`]; Mitsuba's
/// defaults BK7 and air.
fn iors(p: &Plugin) -> Result<(f64, f64), SceneError> {
    let ior = |name: &str, default: f64| -> Result<f64, SceneError> {
        let Some(prop) = p.get(name) else {
            return Ok(default);
        };
        match &prop.value {
            Value::Float(v) => Ok(*v),
            Value::Integer(v) => Ok(*v as f64),
            Value::Text(s) => {
                let key = s.trim().to_ascii_lowercase();
                NAMED_IORS
                    .iter()
                    .find(|(n, _)| *n == key)
                    .map(|&(_, v)| v)
                    .ok_or_else(|| {
                        p.error(
                            name,
                            format!(
                                "{name} = \"{s}\" is not a known material; known: {}",
                                NAMED_IORS
                                    .iter()
                                    .map(|(n, _)| *n)
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })
            }
            _ => Err(p.wrong_type(prop, "a <float> or a <string> naming a material")),
        }
    };
    let int_ior = ior("int_ior", 1.5046)?;
    let ext_ior = ior("ext_ior", 1.000277)?;
    if !(int_ior > 0.0 && ext_ior > 0.0) || int_ior == ext_ior {
        return Err(p.error(
            "int_ior",
            format!(
                "int_ior = {int_ior}, ext_ior = {ext_ior}: the indices must be positive and \
                 differ"
            ),
        ));
    }
    Ok((int_ior, ext_ior))
}

/// `alpha` (or equal `alpha_u`/`alpha_v`) and `distribution`, with Mitsuba's defaults 0.1
/// and Beckmann.
fn roughness(p: &Plugin) -> Result<(f64, DistributionName), SceneError> {
    let alpha = if p.has("alpha_u") || p.has("alpha_v") {
        if p.has("alpha") {
            return Err(p.error(
                "alpha",
                "give either `alpha` or `alpha_u`/`alpha_v`, not both",
            ));
        }
        let (Some(u), Some(v)) = (p.float("alpha_u")?, p.float("alpha_v")?) else {
            let missing = if p.has("alpha_u") {
                "alpha_v"
            } else {
                "alpha_u"
            };
            return Err(p.error("", format!("`{missing}` is missing: give both or neither")));
        };
        if u != v {
            return Err(p.error(
                "alpha_v",
                format!(
                    "alpha_u = {u} differs from alpha_v = {v}: anisotropic roughness is not \
                     supported"
                ),
            ));
        }
        u
    } else {
        p.float("alpha")?.unwrap_or(0.1)
    };
    let distribution = match p.string("distribution")? {
        None => DistributionName::Beckmann,
        Some(d) => match d.to_ascii_lowercase().as_str() {
            "beckmann" => DistributionName::Beckmann,
            "ggx" => DistributionName::Ggx,
            _ => {
                return Err(p.error(
                    "distribution",
                    format!("distribution = \"{d}\": must be beckmann or ggx"),
                ))
            }
        },
    };
    // Visible-normal sampling changes only Mitsuba's noise; we always use it.
    p.boolean("sample_visible")?;
    Ok((alpha, distribution))
}

/// A conductor's index from `material` (a preset) or `eta`/`k`, with Mitsuba's meaning.
fn conductor_index(p: &Plugin) -> Result<ConductorIndex, SceneError> {
    let material = p.string("material")?;
    let eta = p.color("eta")?;
    let k = p.color("k")?;
    let preset = material.as_deref().unwrap_or("none");
    if eta.is_some() || preset == "none" {
        if preset != "none" {
            return Err(p.error("material", "give either `material` or `eta`/`k`, not both"));
        }
        return Ok(match eta {
            // Mitsuba's eta defaults to 0: the index i k reflects everything at every
            // angle, whatever k is.
            None => ConductorIndex::default(),
            // Mitsuba's k defaults to 1 (ours to 0).
            Some(eta) => ConductorIndex {
                metal: None,
                eta: Some(eta),
                k: Some(k.unwrap_or(ColorValue::Grey(1.0))),
            },
        });
    }
    if k.is_some() {
        return Err(p.error("k", "`k` without `eta` cannot be combined with `material`"));
    }
    let metal = CONDUCTOR_PRESETS
        .iter()
        .find(|(name, _)| *name == preset)
        .ok_or_else(|| {
            p.error(
                "material",
                format!(
                    "material = \"{preset}\" is not supported; supported: {}",
                    CONDUCTOR_PRESETS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?
        .1;
    Ok(ConductorIndex {
        metal: metal.map(str::to_string),
        eta: None,
        k: None,
    })
}

// -------------------------------------------------------------------------------------
// Transforms

/// The matrix of one step (column vectors: `M * p`).
fn step_matrix(step: &TransformStep) -> DMat4 {
    match step {
        TransformStep::Translate(v) => DMat4::from_translation(DVec3::from(*v)),
        TransformStep::Scale(s) => DMat4::from_scale(DVec3::from(*s)),
        TransformStep::Rotate { axis, angle_deg } => {
            DMat4::from_axis_angle(DVec3::from(*axis).normalize(), angle_deg.to_radians())
        }
        TransformStep::Matrix(rows) => DMat4::from_cols_array_2d(rows).transpose(),
        TransformStep::LookAt { origin, target, up } => {
            // Mitsuba's frame: +z towards the target, +x = up x z, +y = z x x.
            let origin = DVec3::from(*origin);
            let dir = (DVec3::from(*target) - origin).normalize();
            let left = DVec3::from(*up).cross(dir).normalize();
            let new_up = dir.cross(left);
            DMat4::from_cols(
                left.extend(0.0),
                new_up.extend(0.0),
                dir.extend(0.0),
                origin.extend(1.0),
            )
        }
    }
}

/// The steps composed: each later step is applied after the earlier ones.
fn compose(steps: &[TransformStep]) -> DMat4 {
    steps
        .iter()
        .fold(DMat4::IDENTITY, |m, step| step_matrix(step) * m)
}

/// Eye, look-at point and up of a camera placed by `steps`, if its linear part is a
/// rotation times a positive uniform scale.
#[allow(clippy::type_complexity)]
fn camera_frame(steps: &[TransformStep]) -> Result<([f64; 3], [f64; 3], [f64; 3]), String> {
    let m = compose(steps);
    let linear = DMat3::from_mat4(m);
    let gram = linear.transpose() * linear;
    let s2 = (gram.x_axis.x + gram.y_axis.y + gram.z_axis.z) / 3.0;
    let off = gram - DMat3::IDENTITY * s2;
    let max_off = off
        .to_cols_array()
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let similar = s2 > 0.0 && max_off <= SIMILARITY_TOLERANCE * s2;
    if !similar {
        return Err(
            "the camera's `to_world` scales unevenly or shears; only rotations, translations \
             and uniform scales can be expressed by eye, look_at and up"
                .into(),
        );
    }
    if linear.determinant() <= 0.0 {
        return Err(
            "the camera's `to_world` mirrors (negative determinant): a mirrored image cannot \
             be expressed by eye, look_at and up"
                .into(),
        );
    }
    let eye = m.transform_point3(DVec3::ZERO);
    let look_at = m.transform_point3(DVec3::Z);
    let up = m.transform_vector3(DVec3::Y).normalize();
    Ok((eye.to_array(), look_at.to_array(), up.to_array()))
}

/// Relative size of the off-diagonal entries below which a volume's `to_world` counts as
/// axis-aligned: a rotation by 0 or 360 degrees leaves round-off of about 1e-16.
const AXIS_ALIGNED_TOLERANCE: f64 = 1e-9;

/// The box `min..max` a grid volume's `to_world` makes of the unit cube, if it only
/// translates and scales by positive factors (our grid is axis-aligned and stores its
/// first sample at `min`).
fn grid_box(steps: &[TransformStep]) -> Result<([f64; 3], [f64; 3]), String> {
    let m = compose(steps);
    let linear = DMat3::from_mat4(m);
    let diagonal = DVec3::new(linear.x_axis.x, linear.y_axis.y, linear.z_axis.z);
    let off = [
        linear.x_axis.y,
        linear.x_axis.z,
        linear.y_axis.x,
        linear.y_axis.z,
        linear.z_axis.x,
        linear.z_axis.y,
    ];
    let size = diagonal.abs().max_element();
    if off
        .iter()
        .any(|v| v.abs() > AXIS_ALIGNED_TOLERANCE * size.max(f64::MIN_POSITIVE))
    {
        return Err(format!(
            "`to_world` rotates or shears the grid (linear part {:?}, row-major); our grid \
             is axis-aligned, so only translate and scale are supported",
            linear.transpose().to_cols_array_2d()
        ));
    }
    for (a, axis) in ["x", "y", "z"].into_iter().enumerate() {
        if diagonal[a].is_nan() || diagonal[a] <= 0.0 {
            return Err(format!(
                "`to_world` scales the grid's {axis} axis by {}: only positive scales are \
                 supported (a negative one mirrors the grid)",
                diagonal[a]
            ));
        }
    }
    let min = m.transform_point3(DVec3::ZERO);
    Ok((min.to_array(), (min + diagonal).to_array()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene with a camera and `body`, the body starting on line 3.
    fn scene_with(body: &str) -> String {
        format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><film type=\"hdrfilm\"><rfilter type=\"box\"/></film></sensor>\n{body}\n</scene>\n"
        )
    }

    fn medium(body: &str, name: &str) -> MediumDescription {
        let import = parse_mitsuba_xml(&scene_with(body)).unwrap_or_else(|e| panic!("{e}"));
        assert!(import.warnings.is_empty(), "{:?}", import.warnings);
        import.scene.media[name].clone()
    }

    /// The import fails on the line of `text` holding `needle`, with every one of `words`
    /// in the message.
    fn assert_error(body: &str, needle: &str, words: &[&str]) {
        let text = scene_with(body);
        let e = parse_mitsuba_xml(&text).unwrap_err();
        let line = 1 + text
            .lines()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no line holds {needle}"));
        assert_eq!(e.line, Some(line), "{e}");
        for w in words {
            assert!(e.message.contains(w), "`{w}` not in: {e}");
        }
    }

    #[test]
    fn a_heterogeneous_medium_becomes_a_grid_in_the_volumes_box() {
        let body = r#"<medium type="heterogeneous" id="smoke">
    <volume name="sigma_t" type="gridvolume">
        <string name="filename" value="data/smoke.vol"/>
        <transform name="to_world">
            <scale value="2, 3, 4"/>
            <translate x="-1" y="0.5"/>
            <rotate y="1" angle="360"/>
        </transform>
    </volume>
    <rgb name="albedo" value="0.9, 0.8, 0.7"/>
    <float name="scale" value="25"/>
    <phase type="hg"><float name="g" value="0.3"/></phase>
</medium>"#;
        let MediumDescription::Grid {
            min,
            max,
            density,
            sigma_t,
            albedo,
            scale,
            phase,
        } = medium(body, "smoke")
        else {
            panic!("not a grid")
        };
        // The unit cube scaled, then moved; a whole turn leaves round-off only.
        for (got, want) in min.iter().zip([-1.0, 0.5, 0.0]) {
            assert!((got - want).abs() < 1e-12, "min {min:?}");
        }
        for (got, want) in max.iter().zip([1.0, 3.5, 4.0]) {
            assert!((got - want).abs() < 1e-12, "max {max:?}");
        }
        assert_eq!(
            density,
            VolumeData::File {
                path: "data/smoke.vol".into()
            }
        );
        assert_eq!(sigma_t, ColorValue::Grey(1.0));
        assert_eq!(albedo, ColorValue::Rgb([0.9, 0.8, 0.7]));
        assert_eq!(scale, 25.0);
        assert_eq!(phase, PhaseDescription::Hg { g: 0.3 });
    }

    #[test]
    fn heterogeneous_defaults_are_mitsubas() {
        // No to_world: the unit cube (not the .vol header's box); albedo 0.75,
        // isotropic, scale 1. A constvolume albedo is its value.
        let body = r#"<medium type="heterogeneous" id="a">
    <volume name="sigma_t" type="gridvolume"><string name="filename" value="d.vol"/></volume>
</medium>
<medium type="heterogeneous" id="b">
    <volume type="gridvolume" name="sigma_t"><string name="filename" value="d.vol"/></volume>
    <volume type="constvolume" name="albedo"><float name="value" value="0.5"/></volume>
    <phase type="hg"/>
</medium>"#;
        assert_eq!(
            medium(body, "a"),
            MediumDescription::Grid {
                min: [0.0; 3],
                max: [1.0; 3],
                density: VolumeData::File {
                    path: "d.vol".into()
                },
                sigma_t: ColorValue::Grey(1.0),
                albedo: ColorValue::Grey(0.75),
                scale: 1.0,
                phase: PhaseDescription::Isotropic,
            }
        );
        let MediumDescription::Grid { albedo, phase, .. } = medium(body, "b") else {
            panic!("not a grid")
        };
        assert_eq!(albedo, ColorValue::Grey(0.5));
        assert_eq!(phase, PhaseDescription::Hg { g: 0.8 });
    }

    #[test]
    fn grid_volume_errors_name_the_element_and_its_line() {
        // No filename.
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\">\n</volume>\n</medium>",
            "<volume",
            &["<volume type=\"gridvolume\" name=\"sigma_t\">", "filename"],
        );
        // A volume type we do not have, for the extinction and for the albedo.
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"constvolume\"/>\n</medium>",
            "constvolume",
            &["unsupported volume type `constvolume`", "gridvolume"],
        );
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\"><string name=\"filename\" value=\"d.vol\"/></volume>\n<volume name=\"albedo\" type=\"gridvolume\"><string name=\"filename\" value=\"a.vol\"/></volume>\n</medium>",
            "name=\"albedo\"",
            &["<volume type=\"gridvolume\" name=\"albedo\">", "one albedo"],
        );
        // A rotated grid: the error is at the transform.
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\">\n<string name=\"filename\" value=\"d.vol\"/>\n<transform name=\"to_world\">\n<rotate z=\"1\" angle=\"30\"/>\n</transform>\n</volume>\n</medium>",
            "<transform",
            &["<volume type=\"gridvolume\" name=\"sigma_t\">", "rotates", "translate and scale"],
        );
        // A mirrored grid.
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\">\n<string name=\"filename\" value=\"d.vol\"/>\n<transform name=\"to_world\"><scale y=\"-2\"/></transform>\n</volume>\n</medium>",
            "<transform",
            &["y axis by -2", "mirrors"],
        );
        // The header's box, another filter, a constant or missing extinction.
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\">\n<string name=\"filename\" value=\"d.vol\"/>\n<boolean name=\"use_grid_bbox\" value=\"true\"/>\n</volume>\n</medium>",
            "use_grid_bbox",
            &["use_grid_bbox = true", "to_world"],
        );
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\">\n<string name=\"filename\" value=\"d.vol\"/>\n<string name=\"filter_type\" value=\"nearest\"/>\n</volume>\n</medium>",
            "filter_type",
            &["filter_type = \"nearest\""],
        );
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<float name=\"sigma_t\" value=\"2\"/>\n</medium>",
            "<float",
            &["constant `sigma_t`", "unit cube"],
        );
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<float name=\"scale\" value=\"2\"/>\n</medium>",
            "<medium",
            &["missing <volume name=\"sigma_t\""],
        );
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<volume name=\"sigma_t\" type=\"gridvolume\"><string name=\"filename\" value=\"d.vol\"/></volume>\n<volume name=\"density\" type=\"gridvolume\"/>\n</medium>",
            "density",
            &["no volume property `density`", "sigma_t, albedo"],
        );
        assert_error(
            "<medium type=\"heterogeneous\" id=\"m\">\n<rgb name=\"albedo\" value=\"0.5\"/>\n<volume name=\"albedo\" type=\"constvolume\"/>\n</medium>",
            "constvolume",
            &["`albedo` is given twice", "line 4"],
        );
    }

    #[test]
    fn other_medium_types_are_still_errors() {
        assert_error(
            "<medium type=\"spectra\" id=\"m\"/>",
            "spectra",
            &[
                "unsupported medium type `spectra`",
                "homogeneous, heterogeneous",
            ],
        );
    }
}
