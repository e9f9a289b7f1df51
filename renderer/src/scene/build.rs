//! From a checked description to the scene the integrators read.
//!
//! [`Scene::build`] loads meshes, applies transforms, resolves material and medium
//! names, turns emissive shapes into area lights (one [`Light::Triangle`] per emissive
//! triangle, one [`Light::Sphere`] per emissive sphere), builds the BVH and the camera.
//! Every error names the object (`shapes[3] (obj)`, `materials.white`), the field and
//! the value, and the file and line for meshes.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DAffine3, DMat3, DMat4, DQuat, DVec3};

use super::description::*;
use super::SceneError;
use crate::camera::{Camera, CameraError, CameraParams, FovAxis};
use crate::geometry::{load_obj, SceneGeometry, ShapeId, Sphere, SurfaceInteraction, TriangleMesh};
use crate::integrators::refraction::{RefractingBoundary, RefractingSphere};
use crate::integrators::subsurface::{ObjectShape, SubsurfaceObject};
use crate::lights::{
    ConstantLight, DirectionalLight, Light, LightSampler, PointLight, SphereLight, TriangleLight,
};
use crate::materials::Material;
use crate::media::{Medium, MediumKind};
use crate::spectrum::Spectrum;
use microscatter::diffusion::{ModelKind, RadialProfile};

/// Material, emission and media of one mesh or sphere.
#[derive(Debug, Clone)]
struct SurfaceBinding {
    /// The shape's material (scene index), or the MTL materials by the mesh's local
    /// material index.
    material: u32,
    /// Scene material index per local (MTL) material index, for OBJ meshes.
    local_materials: Vec<u32>,
    /// The area light of each triangle (meshes) or of the sphere, if it emits.
    lights: Vec<Option<u32>>,
    /// Medium on the side opposite the geometric normal (index into `medium_names`).
    interior: Option<u32>,
    /// Medium on the side of the geometric normal.
    exterior: Option<u32>,
}

/// A renderable scene: geometry in a BVH, materials, lights, camera and the settings
/// the description gave.
#[derive(Debug)]
pub struct Scene {
    /// All surfaces.
    pub geometry: SceneGeometry,
    /// The camera.
    pub camera: Camera,
    /// The camera's parameters as built.
    pub camera_params: CameraParams,
    /// Every material, by scene index.
    pub materials: Vec<Material>,
    /// The name of each material (`mtl:<file>:<name>` for MTL materials).
    pub material_names: Vec<String>,
    /// Every light: the description's lights, then area lights in shape order.
    pub lights: Vec<Light>,
    /// Chooses lights by power for next-event estimation.
    pub light_sampler: LightSampler,
    /// Indices of the lights at infinity (seen by escaping rays).
    pub infinite_lights: Vec<usize>,
    /// The names of the media, by index.
    pub medium_names: Vec<String>,
    /// The media, by index (what shapes' `interior`/`exterior` and the camera refer
    /// to).
    pub media: Vec<Medium>,
    /// The medium the camera is in.
    pub camera_medium: Option<u32>,
    /// Integrator and its settings.
    pub integrator: IntegratorDescription,
    /// Samples per pixel and seed.
    pub sampler: SamplerDescription,
    /// Things the user should know (MTL warnings, ignored inputs).
    pub warnings: Vec<String>,
    /// Per medium (by index): the smooth dielectric spheres it fills, for next-event
    /// estimation through their surface ([`crate::integrators::refraction`]).
    pub refracting: Vec<Vec<RefractingBoundary>>,
    /// The objects the diffusion-BSSRDF integrators render by a diffusion model
    /// ([`crate::integrators::subsurface`]); empty for the other integrators.
    pub subsurface: Vec<SubsurfaceObject>,
    subsurface_meshes: Vec<Option<u32>>,
    subsurface_spheres: Vec<Option<u32>>,
    meshes: Vec<SurfaceBinding>,
    spheres: Vec<SurfaceBinding>,
}

/// A shape converted to geometry, before it joins the scene.
enum Built {
    Mesh(TriangleMesh, Vec<crate::geometry::MtlMaterial>),
    Sphere(Sphere),
}

impl Scene {
    /// Check and build `desc`; relative paths resolve against `base_dir`.
    pub fn build(desc: &SceneDescription, base_dir: &Path) -> Result<Scene, SceneError> {
        Scene::build_at(desc, base_dir, None)
    }

    /// [`Scene::build`], with every `table` medium at one wavelength per channel
    /// ([`Medium::from_description_at`]): one pass of a spectral render.
    pub fn build_at(
        desc: &SceneDescription,
        base_dir: &Path,
        wavelengths_nm: Option<[f64; 3]>,
    ) -> Result<Scene, SceneError> {
        if desc.version != SCENE_VERSION {
            return Err(SceneError::new(format!(
                "version: {} is not supported (this build reads version {SCENE_VERSION})",
                desc.version
            )));
        }
        let mut warnings = Vec::new();

        // Materials, by name; the map is ordered, so indices are deterministic.
        let mut materials = Vec::new();
        let mut material_names = Vec::new();
        let mut material_index = BTreeMap::new();
        for (name, m) in &desc.materials {
            let material = Material::from_description(m, base_dir).map_err(|e| SceneError {
                message: format!("materials.{name}: {}", e.message),
                ..e
            })?;
            material_index.insert(name.clone(), materials.len() as u32);
            materials.push(material);
            material_names.push(name.clone());
        }

        let medium_names: Vec<String> = desc.media.keys().cloned().collect();
        let media: Vec<Medium> = desc
            .media
            .iter()
            .map(|(name, m)| Medium::from_description_at(name, m, base_dir, wavelengths_nm))
            .collect::<Result<_, _>>()?;
        let medium = |field: &str, name: &Option<String>| -> Result<Option<u32>, SceneError> {
            match name {
                None => Ok(None),
                Some(n) => medium_names
                    .iter()
                    .position(|m| m == n)
                    .map(|i| Some(i as u32))
                    .ok_or_else(|| {
                        SceneError::new(format!(
                            "{field}: no medium named {n:?} (media: {})",
                            list_or_none(medium_names.iter())
                        ))
                    }),
            }
        };

        let mut lights = Vec::new();
        for (i, l) in desc.lights.iter().enumerate() {
            lights.push(build_light(l).map_err(|e| SceneError::new(format!("lights[{i}]: {e}")))?);
        }

        let mut meshes = Vec::new();
        let mut mesh_bindings = Vec::new();
        let mut spheres = Vec::new();
        let mut sphere_bindings = Vec::new();
        for (i, shape) in desc.shapes.iter().enumerate() {
            let what = format!("shapes[{i}] ({})", shape.type_name());
            let common = shape.common();
            let wrap = |e: String| SceneError::new(format!("{what}: {e}"));
            let to_world = transform_of(&common.transform).map_err(wrap)?;
            let built = build_shape(shape, &to_world, base_dir, &what, &mut warnings)?;
            let interior = medium(&format!("{what}: interior"), &common.interior)?;
            let exterior = medium(&format!("{what}: exterior"), &common.exterior)?;
            let named_material = match &common.material {
                Some(name) => Some(*material_index.get(name).ok_or_else(|| {
                    wrap(format!(
                        "material: no material named {name:?} (materials: {})",
                        list_or_none(desc.materials.keys())
                    ))
                })?),
                None => None,
            };
            let emission = match &common.emitter {
                Some(EmitterDescription::Area {
                    radiance,
                    two_sided,
                }) => Some((
                    color("emitter.radiance", radiance, f64::INFINITY).map_err(wrap)?,
                    *two_sided,
                )),
                None => None,
            };
            match built {
                Built::Mesh(mut mesh, mtl) => {
                    if common.flip_normals {
                        mesh = flipped(&mesh);
                    }
                    // MTL materials become two-sided Lambertian materials; MTL emission
                    // (Ke) makes their triangles one-sided area lights.
                    let mut local_materials = Vec::new();
                    let mut local_emission = Vec::new();
                    for m in &mtl {
                        let kd = Spectrum::from(m.diffuse.to_array());
                        let material = Material::diffuse(kd).map_err(|e| SceneError {
                            message: format!("{what}: MTL material {:?}: {}", m.name, e.message),
                            file: Some(m.file.clone()),
                            line: Some(m.line),
                        })?;
                        local_materials.push(materials.len() as u32);
                        materials.push(Material::TwoSided(Box::new(material)));
                        material_names.push(format!("mtl:{}:{}", m.file.display(), m.name));
                        local_emission.push(Spectrum::from(m.emission.to_array()));
                    }
                    let default_material = match named_material {
                        Some(m) => m,
                        None => {
                            let untyped = mesh.triangle_materials().iter().any(|m| m.is_none());
                            if untyped || mtl.is_empty() {
                                return Err(wrap(
                                    "material: missing (a shape needs a material unless every face of its OBJ has an MTL material)"
                                        .into(),
                                ));
                            }
                            u32::MAX
                        }
                    };
                    let mut tri_lights = vec![None; mesh.len()];
                    let mut emitting_area = 0.0;
                    for (t, slot) in tri_lights.iter_mut().enumerate() {
                        let (radiance, two_sided) = match (emission, mesh.triangle_materials()[t]) {
                            (Some(e), _) => e,
                            (None, Some(local)) if named_material.is_none() => {
                                let ke = local_emission[local as usize];
                                if ke.is_black() {
                                    continue;
                                }
                                (ke, false)
                            }
                            _ => continue,
                        };
                        let tri = mesh.triangle(t);
                        if tri.is_degenerate() {
                            continue;
                        }
                        let (p0, p1, p2) = (tri.p0, tri.p1, tri.p2);
                        let light = TriangleLight::new(p0, p1, p2, radiance, two_sided)
                            .map_err(|e| wrap(format!("emitter: triangle {t}: {e}")))?;
                        emitting_area += tri.area();
                        *slot = Some(lights.len() as u32);
                        lights.push(Light::Triangle(light));
                    }
                    if emission.is_some() && emitting_area == 0.0 {
                        return Err(wrap("emitter: the shape has zero area".into()));
                    }
                    mesh_bindings.push(SurfaceBinding {
                        material: default_material,
                        local_materials,
                        lights: tri_lights,
                        interior,
                        exterior,
                    });
                    meshes.push(mesh);
                }
                Built::Sphere(sphere) => {
                    if common.flip_normals {
                        return Err(wrap("flip_normals: not supported on spheres".into()));
                    }
                    let material = named_material.ok_or_else(|| {
                        wrap("material: missing (every surface needs a material; use a \"null\" material for a pure medium boundary)".into())
                    })?;
                    let light = match emission {
                        Some((radiance, two_sided)) => {
                            let l = SphereLight::new(
                                sphere.center(),
                                sphere.radius(),
                                radiance,
                                two_sided,
                            )
                            .map_err(|e| wrap(format!("emitter: {e}")))?;
                            lights.push(Light::Sphere(l));
                            Some(lights.len() as u32 - 1)
                        }
                        None => None,
                    };
                    sphere_bindings.push(SurfaceBinding {
                        material,
                        local_materials: Vec::new(),
                        lights: vec![light],
                        interior,
                        exterior,
                    });
                    spheres.push(sphere);
                }
            }
        }

        let geometry = SceneGeometry::new(meshes, spheres);
        let bounds = geometry.bounds();
        let (center, radius) = if bounds.is_empty() {
            (DVec3::ZERO, 1.0)
        } else {
            let c = 0.5 * (bounds.min + bounds.max);
            (c, (0.5 * (bounds.max - bounds.min).length()).max(1e-6))
        };
        for l in &mut lights {
            l.preprocess(center, radius);
        }
        let infinite_lights = (0..lights.len())
            .filter(|&i| lights[i].is_infinite())
            .collect();
        let light_sampler = LightSampler::balanced(&lights, center);
        let (subsurface, subsurface_meshes, subsurface_spheres) =
            match desc.integrator.diffusion_model() {
                Some(kind) => subsurface_objects(
                    kind,
                    &geometry,
                    &mesh_bindings,
                    &sphere_bindings,
                    &materials,
                    &media,
                    &medium_names,
                    &mut warnings,
                )?,
                None => (Vec::new(), Vec::new(), Vec::new()),
            };
        let refracting = refracting_boundaries(
            &geometry,
            &sphere_bindings,
            &materials,
            &lights,
            media.len(),
        );

        let (camera_params, camera_medium) = camera_of(&desc.camera)?;
        let camera = Camera::new(&camera_params).map_err(camera_error)?;
        let camera_medium = medium("camera.medium", &camera_medium)?;

        let settings = desc.integrator.settings();
        if settings.max_depth < -1 || settings.max_depth == 0 {
            return Err(SceneError::new(format!(
                "integrator.max_depth: {} must be -1 (unbounded) or at least 1",
                settings.max_depth
            )));
        }
        if desc.sampler.spp == 0 {
            return Err(SceneError::new("sampler.spp: 0 must be at least 1"));
        }
        if matches!(
            desc.integrator,
            IntegratorDescription::Volpath(_) | IntegratorDescription::Volpathmis(_)
        ) {
            warnings.extend(dielectric_boundary_warnings(
                &mesh_bindings,
                &sphere_bindings,
                &materials,
                &medium_names,
            ));
        }
        if lights.is_empty() {
            warnings.push("the scene has no lights and no emitters: the image is black".into());
        }

        Ok(Scene {
            geometry,
            camera,
            camera_params,
            materials,
            material_names,
            lights,
            light_sampler,
            infinite_lights,
            medium_names,
            media,
            camera_medium,
            integrator: desc.integrator.clone(),
            sampler: desc.sampler.clone(),
            warnings,
            refracting,
            subsurface,
            subsurface_meshes,
            subsurface_spheres,
            meshes: mesh_bindings,
            spheres: sphere_bindings,
        })
    }

    /// The subsurface object a hit is on, if any.
    #[inline]
    pub fn subsurface_object(&self, hit: &SurfaceInteraction) -> Option<&SubsurfaceObject> {
        let index = match hit.shape {
            ShapeId::Triangle { mesh, .. } => self.subsurface_meshes.get(mesh as usize)?,
            ShapeId::Sphere { sphere } => self.subsurface_spheres.get(sphere as usize)?,
        };
        index.map(|i| &self.subsurface[i as usize])
    }

    /// The smooth dielectric sphere filled with medium `medium` that contains `p`.
    #[inline]
    pub fn refracting_boundary(&self, medium: u32, p: DVec3) -> Option<&RefractingBoundary> {
        self.refracting
            .get(medium as usize)?
            .iter()
            .find(|b| p.distance_squared(b.sphere.center) < b.sphere.radius * b.sphere.radius)
    }

    fn binding(&self, shape: ShapeId) -> (&SurfaceBinding, usize) {
        match shape {
            ShapeId::Triangle { mesh, triangle } => {
                (&self.meshes[mesh as usize], triangle as usize)
            }
            ShapeId::Sphere { sphere } => (&self.spheres[sphere as usize], 0),
        }
    }

    /// The material at a hit.
    #[inline]
    pub fn material(&self, hit: &SurfaceInteraction) -> &Material {
        let (b, _) = self.binding(hit.shape);
        let index = match hit.material {
            Some(local) if b.material == u32::MAX => b.local_materials[local as usize],
            _ => b.material,
        };
        &self.materials[index as usize]
    }

    /// The area light at a hit, if the surface emits.
    #[inline]
    pub fn area_light(&self, hit: &SurfaceInteraction) -> Option<usize> {
        let (b, i) = self.binding(hit.shape);
        b.lights[i].map(|l| l as usize)
    }

    /// The media (inside, outside) of the surface hit, as indices into `media`.
    pub fn medium_interface(&self, hit: &SurfaceInteraction) -> (Option<u32>, Option<u32>) {
        let (b, _) = self.binding(hit.shape);
        (b.interior, b.exterior)
    }

    /// The medium a path is in after leaving the surface `hit` in direction `w`, if it
    /// was in `current` before: a surface that names an interior or exterior medium is
    /// a boundary (the interior is on the side opposite the geometric normal); any
    /// other surface leaves the medium unchanged (Mitsuba's rule).
    #[inline]
    pub fn medium_after(
        &self,
        hit: &SurfaceInteraction,
        w: DVec3,
        current: Option<u32>,
    ) -> Option<u32> {
        let (b, _) = self.binding(hit.shape);
        if b.interior.is_none() && b.exterior.is_none() {
            current
        } else if w.dot(hit.geometric_normal) > 0.0 {
            b.exterior
        } else {
            b.interior
        }
    }

    /// Whether any medium is present (surfaces, or the camera, inside one).
    pub fn has_media(&self) -> bool {
        !self.media.is_empty()
            && (self.camera_medium.is_some()
                || self
                    .meshes
                    .iter()
                    .chain(&self.spheres)
                    .any(|b| b.interior.is_some() || b.exterior.is_some()))
    }
}

fn list_or_none<'a>(names: impl Iterator<Item = &'a String>) -> String {
    let v: Vec<&str> = names.map(|s| s.as_str()).collect();
    if v.is_empty() {
        "none defined".into()
    } else {
        v.join(", ")
    }
}

/// A colour that must be finite, >= 0 and at most `max`.
fn color(field: &str, c: &ColorValue, max: f64) -> Result<Spectrum, String> {
    let rgb = c.rgb();
    if rgb.iter().all(|v| v.is_finite() && *v >= 0.0 && *v <= max) {
        Ok(Spectrum::from(rgb))
    } else if max.is_finite() {
        Err(format!("{field}: {rgb:?} must lie in [0, {max}]"))
    } else {
        Err(format!("{field}: {rgb:?} must be finite and >= 0"))
    }
}

fn vec3(field: &str, v: [f64; 3]) -> Result<DVec3, String> {
    let v = DVec3::from_array(v);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{field}: {v} must be finite"))
    }
}

fn build_light(l: &LightDescription) -> Result<Light, String> {
    Ok(match l {
        LightDescription::Point {
            position,
            intensity,
        } => Light::Point(
            PointLight::new(
                vec3("position", *position)?,
                color("intensity", intensity, f64::INFINITY)?,
            )
            .map_err(|e| e.to_string())?,
        ),
        LightDescription::Directional {
            direction,
            irradiance,
        } => Light::Directional(
            DirectionalLight::new(
                vec3("direction", *direction)?,
                color("irradiance", irradiance, f64::INFINITY)?,
            )
            .map_err(|e| e.to_string())?,
        ),
        LightDescription::Constant { radiance } => Light::Constant(
            ConstantLight::new(color("radiance", radiance, f64::INFINITY)?)
                .map_err(|e| e.to_string())?,
        ),
    })
}

/// Reduced albedo below which diffusion is warned about (the dipoles' error against a
/// random walk grows past ~10 % there, `tests/diffusion.rs`).
const DIFFUSION_MIN_ALBEDO: f64 = 0.9;

/// Object size (radius, or half the bounding-box diagonal) in reduced mean free paths
/// below which diffusion is warned about.
const DIFFUSION_MIN_OPTICAL_SIZE: f64 = 10.0;

/// The subsurface objects of the diffusion integrators: every smooth dielectric shape
/// with a homogeneous interior medium, and per mesh and sphere its object index.
/// Warns once per medium outside the diffusion regime.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn subsurface_objects(
    kind: ModelKind,
    geometry: &SceneGeometry,
    meshes: &[SurfaceBinding],
    spheres: &[SurfaceBinding],
    materials: &[Material],
    media: &[Medium],
    medium_names: &[String],
    warnings: &mut Vec<String>,
) -> Result<(Vec<SubsurfaceObject>, Vec<Option<u32>>, Vec<Option<u32>>), SceneError> {
    let mut objects = Vec::new();
    let mut warned = Vec::new();
    let mut warned_energy = Vec::new();
    let mut object = |shape: ObjectShape,
                      b: &SurfaceBinding,
                      size: f64,
                      objects: &mut Vec<SubsurfaceObject>|
     -> Result<Option<u32>, SceneError> {
        let (Some(m), Some(Material::Dielectric(d))) =
            (b.interior, materials.get(b.material as usize))
        else {
            return Ok(None);
        };
        let name = &medium_names[m as usize];
        let medium = &media[m as usize];
        let MediumKind::Homogeneous(h) = &medium.kind else {
            return Err(SceneError::new(format!(
                "media.{name}: the {} integrator needs a homogeneous medium inside a dielectric shape (this one is a grid); use volpath",
                kind.name()
            )));
        };
        let sigma_s = h.sigma_s();
        let sigma_a = h.sigma_t() - sigma_s;
        let g = medium.phase.mean_cosine();
        let o = SubsurfaceObject::new(
            shape,
            kind,
            [0, 1, 2].map(|c| sigma_a[c].max(0.0)),
            [0, 1, 2].map(|c| sigma_s[c]),
            g,
            d.eta(),
        )
        .map_err(|e| SceneError::new(format!("media.{name}: {e}")))?;
        let (albedo, mfp) = o.regime();
        if !warned.contains(&m)
            && (albedo < DIFFUSION_MIN_ALBEDO || size < DIFFUSION_MIN_OPTICAL_SIZE * mfp)
        {
            warned.push(m);
            warnings.push(format!(
                "media.{name}: outside the regime of diffusion (reduced albedo {albedo:.3}, \
                 needs >= {DIFFUSION_MIN_ALBEDO}; object size {:.3} reduced mean free paths, \
                 needs >= {DIFFUSION_MIN_OPTICAL_SIZE}): the {} will be inaccurate, volpath is the reference",
                size / mfp,
                kind.name()
            ));
        }
        // The directional dipole as published returns more light than it receives at
        // reduced albedos close to 1 (its normal-incidence total reflectance is 1.24 at
        // alpha' = 1, eta = 1.3; `src/diffusion/directional_dipole.rs`).
        let total = (0..3)
            .map(|c| o.model(c).total_reflectance())
            .fold(0.0, f64::max);
        if kind == ModelKind::DirectionalDipole && total > 1.0 && !warned_energy.contains(&m) {
            warned_energy.push(m);
            warnings.push(format!(
                "media.{name}: the directional dipole returns more light than it receives here \
                 (total diffuse reflectance {total:.3} at normal incidence, reduced albedo {albedo:.4}): \
                 the object will be too bright; better_dipole conserves energy"
            ));
        }
        objects.push(o);
        Ok(Some(objects.len() as u32 - 1))
    };
    let mut of_meshes = Vec::with_capacity(meshes.len());
    for (i, (b, mesh)) in meshes.iter().zip(geometry.meshes()).enumerate() {
        let size = mesh_half_diagonal(mesh);
        of_meshes.push(object(ObjectShape::Mesh(i as u32), b, size, &mut objects)?);
    }
    let mut of_spheres = Vec::with_capacity(spheres.len());
    for (i, (b, sphere)) in spheres.iter().zip(geometry.spheres()).enumerate() {
        of_spheres.push(object(
            ObjectShape::Sphere(i as u32),
            b,
            sphere.radius(),
            &mut objects,
        )?);
    }
    Ok((objects, of_meshes, of_spheres))
}

/// Half the diagonal of a mesh's bounding box.
fn mesh_half_diagonal(mesh: &TriangleMesh) -> f64 {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in mesh.positions() {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if lo.x > hi.x {
        0.0
    } else {
        0.5 * (hi - lo).length()
    }
}

/// One warning per medium that a dielectric mesh or a rough dielectric sphere
/// encloses: refracted next-event estimation covers smooth spheres only, so such a
/// medium is lit from outside only by paths that find the light by chance.
fn dielectric_boundary_warnings(
    meshes: &[SurfaceBinding],
    spheres: &[SurfaceBinding],
    materials: &[Material],
    medium_names: &[String],
) -> Vec<String> {
    let material = |b: &SurfaceBinding| materials.get(b.material as usize);
    let mesh_media = meshes.iter().filter(|b| {
        matches!(
            material(b),
            Some(Material::Dielectric(_) | Material::RoughDielectric(_))
        )
    });
    let sphere_media = spheres
        .iter()
        .filter(|b| matches!(material(b), Some(Material::RoughDielectric(_))));
    let mut media: Vec<u32> = mesh_media
        .chain(sphere_media)
        .filter_map(|b| b.interior)
        .collect();
    media.sort_unstable();
    media.dedup();
    media
        .into_iter()
        .map(|m| {
            format!(
                "media.{}: bounded by a dielectric mesh or rough dielectric sphere; \
                 next-event estimation reaches lights outside a medium only through smooth \
                 dielectric spheres, so inside this one light is found by chance (expect \
                 noise, and no light at all from point or directional lights)",
                medium_names[m as usize]
            )
        })
        .collect()
}

/// The smooth dielectric spheres each medium fills (its interior), and which lights lie
/// wholly outside each.
fn refracting_boundaries(
    geometry: &SceneGeometry,
    bindings: &[SurfaceBinding],
    materials: &[Material],
    lights: &[Light],
    media: usize,
) -> Vec<Vec<RefractingBoundary>> {
    let mut out = vec![Vec::new(); media];
    for (i, (sphere, b)) in geometry.spheres().iter().zip(bindings).enumerate() {
        let (Some(m), Material::Dielectric(d)) = (b.interior, &materials[b.material as usize])
        else {
            continue;
        };
        let shape = RefractingSphere {
            center: sphere.center(),
            radius: sphere.radius(),
            eta: d.eta(),
        };
        let lights_outside = lights
            .iter()
            .map(|l| match l.bounding_sphere() {
                Some((c, r)) => c.distance(shape.center) > shape.radius + r,
                None => true, // at infinity
            })
            .collect();
        out[m as usize].push(RefractingBoundary {
            shape: ShapeId::Sphere { sphere: i as u32 },
            sphere: shape,
            lights_outside,
        });
    }
    out
}

/// The object-to-world transform of a list of steps (the first step applies first).
pub fn transform_of(steps: &[TransformStep]) -> Result<DAffine3, String> {
    let mut m = DAffine3::IDENTITY;
    for (k, step) in steps.iter().enumerate() {
        let field = format!("transform[{k}]");
        let t = match step {
            TransformStep::Translate(v) => DAffine3::from_translation(vec3(&field, *v)?),
            TransformStep::Scale(v) => {
                let s = vec3(&field, *v)?;
                if s.x == 0.0 || s.y == 0.0 || s.z == 0.0 {
                    return Err(format!("{field}: scale {s} has a zero factor"));
                }
                DAffine3::from_scale(s)
            }
            TransformStep::Rotate { axis, angle_deg } => {
                let a = vec3(&field, *axis)?;
                if a.length() == 0.0 || !angle_deg.is_finite() {
                    return Err(format!(
                        "{field}: rotate needs a non-zero axis and a finite angle, got axis {a}, angle {angle_deg}"
                    ));
                }
                DAffine3::from_quat(DQuat::from_axis_angle(
                    a.normalize(),
                    angle_deg.to_radians(),
                ))
            }
            TransformStep::Matrix(rows) => {
                if rows.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(format!("{field}: matrix {rows:?} has a non-finite entry"));
                }
                if rows[3] != [0.0, 0.0, 0.0, 1.0] {
                    return Err(format!(
                        "{field}: matrix last row {:?} must be [0, 0, 0, 1] (no projective transforms)",
                        rows[3]
                    ));
                }
                DAffine3::from_mat4(DMat4::from_cols_array_2d(rows).transpose())
            }
            TransformStep::LookAt { origin, target, up } => {
                let (o, t, u) = (
                    vec3(&field, *origin)?,
                    vec3(&field, *target)?,
                    vec3(&field, *up)?,
                );
                let dir = (t - o).normalize_or_zero();
                let left = u.cross(dir).normalize_or_zero();
                if dir == DVec3::ZERO || left == DVec3::ZERO {
                    return Err(format!(
                        "{field}: look_at needs target != origin and up not parallel to the view (origin {o}, target {t}, up {u})"
                    ));
                }
                let new_up = dir.cross(left);
                DAffine3::from_mat3_translation(DMat3::from_cols(left, new_up, dir), o)
            }
        };
        m = t * m;
    }
    if m.matrix3.determinant().abs() < 1e-300 || !m.matrix3.determinant().is_finite() {
        return Err("transform: the matrix is singular".into());
    }
    Ok(m)
}

fn build_shape(
    shape: &ShapeDescription,
    to_world: &DAffine3,
    base_dir: &Path,
    what: &str,
    warnings: &mut Vec<String>,
) -> Result<Built, SceneError> {
    let wrap = |e: String| SceneError::new(format!("{what}: {e}"));
    let mesh_err = |e: crate::geometry::MeshError| wrap(e.to_string());
    Ok(match shape {
        ShapeDescription::Obj {
            path, face_normals, ..
        } => {
            let full = base_dir.join(path);
            let model = load_obj(&full).map_err(|e| SceneError {
                file: Some(e.file.clone()),
                line: e.line,
                message: format!("{what}: {}", e.kind),
            })?;
            for w in &model.warnings {
                warnings.push(format!("{}: {w}", full.display()));
            }
            let mut mesh = model.mesh;
            if *face_normals {
                mesh = mesh.without_normals();
            }
            mesh.transform(to_world);
            Built::Mesh(mesh, model.materials)
        }
        ShapeDescription::Sphere { center, radius, .. } => {
            let c = vec3("center", *center).map_err(wrap)?;
            if !(*radius > 0.0 && radius.is_finite()) {
                return Err(wrap(format!(
                    "radius: {radius} must be positive and finite"
                )));
            }
            // The linear part must be a rotation times a uniform scale.
            let m = to_world.matrix3;
            let s = m.determinant().abs().cbrt();
            let gram = m.transpose() * m;
            let off = (gram - DMat3::from_diagonal(DVec3::splat(s * s)))
                .to_cols_array()
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()));
            if off > 1e-9 * s * s {
                // The lengths of the images of the unit axes (the scale factors when
                // the scale is applied first), rounded for the message.
                let scales =
                    [m.x_axis, m.y_axis, m.z_axis].map(|a| (a.length() * 1e6).round() / 1e6);
                return Err(wrap(format!(
                    "transform: stretches the sphere's x, y, z axes by {scales:?}; a sphere can only be translated, rotated and scaled uniformly"
                )));
            }
            let sphere = Sphere::new(to_world.transform_point3(c), radius * s)
                .map_err(|e| wrap(e.to_string()))?;
            Built::Sphere(sphere)
        }
        ShapeDescription::Rectangle { .. } => {
            let p = vec![
                DVec3::new(-1.0, -1.0, 0.0),
                DVec3::new(1.0, -1.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(-1.0, 1.0, 0.0),
            ];
            let mut mesh = TriangleMesh::new(p, vec![[0, 1, 2], [0, 2, 3]]).map_err(mesh_err)?;
            mesh.transform(to_world);
            Built::Mesh(mesh, Vec::new())
        }
        ShapeDescription::Cube { .. } => {
            let mut mesh = unit_cube().map_err(mesh_err)?;
            mesh.transform(to_world);
            Built::Mesh(mesh, Vec::new())
        }
        ShapeDescription::Mesh {
            positions,
            triangles,
            ..
        } => {
            let p = positions.iter().map(|v| DVec3::from_array(*v)).collect();
            let mut mesh = TriangleMesh::new(p, triangles.clone()).map_err(mesh_err)?;
            mesh.transform(to_world);
            Built::Mesh(mesh, Vec::new())
        }
    })
}

/// The cube `[-1, 1]^3`, two triangles per face, wound counter-clockwise seen from
/// outside (outward geometric normals).
fn unit_cube() -> Result<TriangleMesh, crate::geometry::MeshError> {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let n = DVec3::from_array(std::array::from_fn(|i| if i == axis { sign } else { 0.0 }));
            // Two tangents with u x v = n.
            let u = DVec3::from_array(std::array::from_fn(|i| {
                if i == (axis + 1) % 3 {
                    1.0
                } else {
                    0.0
                }
            }));
            let v = n.cross(u);
            let base = positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                positions.push(n + a * u + b * v);
            }
            triangles.push([base, base + 1, base + 2]);
            triangles.push([base, base + 2, base + 3]);
        }
    }
    TriangleMesh::new(positions, triangles)
}

/// The mesh with every triangle's winding reversed and its normals negated.
fn flipped(mesh: &TriangleMesh) -> TriangleMesh {
    let triangles = mesh
        .triangles()
        .iter()
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    let mut out = TriangleMesh::new(mesh.positions().to_vec(), triangles)
        .expect("same vertices, same indices");
    if let Some(n) = mesh.normals() {
        out = out
            .with_normals(n.iter().map(|v| -*v).collect())
            .expect("same length");
    }
    if let Some(uv) = mesh.uvs() {
        out = out.with_uvs(uv.to_vec()).expect("same length");
    }
    out.with_triangle_materials(mesh.triangle_materials().to_vec())
        .expect("same length")
}

/// A camera error with the field spelled as in the scene file (`camera.fov_deg: 180:
/// ...`, not the camera's own `fov`).
fn camera_error(e: CameraError) -> SceneError {
    let field = match e.field {
        "fov" => "fov_deg",
        "resolution" => "width and camera.height",
        f => f,
    };
    SceneError::new(format!("camera.{field}: {}: {}", e.value, e.reason))
}

fn camera_of(c: &CameraDescription) -> Result<(CameraParams, Option<String>), SceneError> {
    let CameraDescription::Perspective {
        eye,
        look_at,
        up,
        fov_deg,
        fov_axis,
        width,
        height,
        aperture_radius,
        focus_distance,
        medium,
    } = c;
    let fov_axis = FovAxis::from_name(fov_axis).map_err(camera_error)?;
    Ok((
        CameraParams {
            eye: DVec3::from_array(*eye),
            look_at: DVec3::from_array(*look_at),
            up: DVec3::from_array(*up),
            fov_deg: *fov_deg,
            fov_axis,
            width: *width,
            height: *height,
            aperture_radius: *aperture_radius,
            focus_distance: *focus_distance,
        },
        medium.clone(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_steps_apply_in_order() {
        let m = transform_of(&[
            TransformStep::Scale([2.0, 2.0, 2.0]),
            TransformStep::Translate([1.0, 0.0, 0.0]),
        ])
        .unwrap();
        assert!((m.transform_point3(DVec3::ONE) - DVec3::new(3.0, 2.0, 2.0)).length() < 1e-12);
        let r = transform_of(&[TransformStep::Rotate {
            axis: [0.0, 0.0, 1.0],
            angle_deg: 90.0,
        }])
        .unwrap();
        assert!((r.transform_point3(DVec3::X) - DVec3::Y).length() < 1e-12);
        let e = transform_of(&[TransformStep::Matrix([
            [1.0, 0.0, 0.0, 0.0],
            [0.0, f64::NAN, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ])])
        .unwrap_err();
        assert!(
            e.contains("transform[0]") && e.contains("non-finite"),
            "{e}"
        );
    }

    #[test]
    fn unit_cube_normals_point_outward() {
        let cube = unit_cube().unwrap();
        assert_eq!(cube.len(), 12);
        for i in 0..12 {
            let t = cube.triangle(i);
            let (p0, p1, p2) = (t.p0, t.p1, t.p2);
            let n = (p1 - p0).cross(p2 - p0);
            let centre = (p0 + p1 + p2) / 3.0;
            assert!(n.dot(centre) > 0.0, "face {i} points inward");
        }
    }
}
