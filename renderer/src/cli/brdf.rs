//! `microscatter brdf`: surface reflection. `brdf fresnel` prints the exact Fresnel
//! reflectance of a planar interface (library: `microscatter::fresnel`); `brdf albedo`
//! the directional albedo of a rough mirror by deterministic quadrature (library:
//! `microscatter::microfacet::albedo`).

use std::io::Write;

use clap::{Args, Subcommand};
use num_complex::Complex64;
use serde::Serialize;

use microscatter::bsdf::EnergyTable;
use microscatter::fresnel;
use microscatter::medium::IndexSpectrum;
use microscatter::microfacet::{directional_albedo, Masking, Ndf};

use super::CliResult;

/// One row of `brdf fresnel --json` (fields in this order).
#[derive(Serialize)]
struct FresnelRow {
    theta_deg: f64,
    r: f64,
    rs: f64,
    rp: f64,
}

#[derive(Args)]
pub struct BrdfArgs {
    #[command(subcommand)]
    command: BrdfCommand,
}

#[derive(Subcommand)]
enum BrdfCommand {
    /// Exact Fresnel reflectance (unpolarised, s and p) of a planar interface, for a
    /// dielectric (with total internal reflection) or an absorbing far side.
    Fresnel(FresnelArgs),
    /// Directional albedo E(mu) = int f cos(theta_i) dwi of the rough conductor with
    /// Fresnel = 1, by adaptive deterministic quadrature (absolute error <= 1e-6).
    Albedo(AlbedoArgs),
    /// Kulla-Conty energy-compensation table: E(mu, alpha) and E_avg(alpha) of the rough
    /// mirror, or with --dielectric E(mu, alpha, eta) of the rough dielectric from both
    /// sides, by deterministic quadrature, written as JSON (tables/energy/).
    Energy(EnergyArgs),
    /// An isotropic BRDF table at MERL resolution (90 x 90 x 180, RGB) from a
    /// microfacet model: the MERL .binary format, or an OpenEXR image with a JSON
    /// description beside it.
    Table(TableArgs),
    /// A microsurface (random, with Beckmann or GGX slopes, or a height map): its
    /// slope statistics, normal distribution and masking against microfacet theory;
    /// optionally written as an OpenEXR height map.
    Surface(super::microgeometry::SurfaceCommand),
    /// The BRDF of a microsurface with mirror or conductor facets, measured by tracing
    /// rays with every bounce (a virtual gonioreflectometer), written as JSON.
    Measure(super::microgeometry::MeasureCommand),
}

#[derive(Args)]
struct TableArgs {
    /// Normal distribution: ggx or beckmann.
    #[arg(long, default_value = "ggx")]
    model: String,
    /// Isotropic roughness alpha.
    #[arg(long, allow_hyphen_values = true)]
    alpha: f64,
    /// Masking-shadowing: height-correlated or separable.
    #[arg(long, default_value = "height-correlated")]
    masking: String,
    /// Real part of the conductor's index (all channels).
    #[arg(long, allow_hyphen_values = true)]
    n: Option<f64>,
    /// Imaginary part of the conductor's index (all channels).
    #[arg(long, allow_hyphen_values = true)]
    k: Option<f64>,
    /// A built-in material (e.g. gold, copper) instead of --n/--k: its index at the RGB
    /// band centres (about 600, 539 and 453 nm).
    #[arg(long, conflicts_with_all = ["n", "k"])]
    material: Option<String>,
    /// Add the Kulla-Conty multiple-scattering lobe (height-correlated masking only).
    #[arg(long)]
    compensate: bool,
    /// Measure the table on explicit microgeometry instead of evaluating the formula: a
    /// random surface with --model slopes of roughness --alpha (or --height-map), its
    /// facets of the given index, traced with every bounce.
    #[arg(long, conflicts_with = "compensate")]
    microgeometry: bool,
    #[command(flatten)]
    surface: super::microgeometry::SurfaceArgs,
    #[command(flatten)]
    gonio: super::microgeometry::GonioArgs,
    /// Output: NAME.binary (MERL format) or NAME.exr (OpenEXR, 180 x 8100 RGB float:
    /// x = phi_d cell, y = theta_d cell + 90 theta_h cell, plus NAME.json).
    #[arg(long)]
    out: std::path::PathBuf,
}

/// Write the table `microscatter brdf table ARGS --out OUT` writes (for `demo`, which
/// renders a scene with it). Refuses to overwrite what microscatter did not write, as
/// the command does.
pub fn write_table_from_args(args: &[&str], out: &std::path::Path) -> CliResult {
    #[derive(clap::Parser)]
    struct TableCommand {
        #[command(flatten)]
        table: TableArgs,
    }
    let mut argv: Vec<std::ffi::OsString> = vec!["table".into()];
    argv.extend(args.iter().map(Into::into));
    argv.extend(["--out".into(), out.as_os_str().to_owned()]);
    let parsed = <TableCommand as clap::Parser>::try_parse_from(argv)
        .map_err(|e| format!("brdf table {}: {e}", args.join(" ")))?;
    run_table(parsed.table)
}

fn run_table(a: TableArgs) -> CliResult {
    use microscatter::bsdf::merl;
    use microscatter::bsdf::{Bsdf, CompensatedConductor, MerlBrdf, RoughConductor};
    use microscatter::fresnel::Fresnel;
    let masking = parse_masking(&a.masking)?;
    let ndf =
        Ndf::from_name(&a.model, a.alpha, a.alpha).map_err(|e| format!("--model/--alpha: {e}"))?;
    let etas = conductor_etas(a.n, a.k, a.material.as_deref())?
        .ok_or("give --n and --k, or --material")?;
    let fresnel: Vec<Fresnel> = etas
        .iter()
        .map(|&eta| Fresnel::conductor(eta).map_err(|e| format!("--n/--k: {e}")))
        .collect::<Result<_, _>>()?;
    let ext = a.out.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext != "binary" && ext != "exr" {
        return Err(format!(
            "--out {}: the file must end in .binary (MERL) or .exr",
            a.out.display()
        ));
    }
    let json_path = a.out.with_extension("json");
    // The JSON description carries the generator mark; it vouches for the data file it
    // names, so a table is replaced only when its description says microscatter wrote it.
    super::medium::check_overwrite(&json_path, false)?;
    if a.out.exists() {
        let described = std::fs::read_to_string(&json_path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| v["file"].as_str() == Some(&*a.out.display().to_string()));
        if !described {
            return Err(format!(
                "{} exists and no microscatter description ({}) names it; not overwriting it",
                a.out.display(),
                json_path.display()
            ));
        }
    }
    let energy: Option<EnergyTable> = if a.compensate {
        if masking != Masking::HeightCorrelated {
            return Err("--compensate uses the height-correlated energy tables".into());
        }
        Some(committed_energy_table(ndf.name())?)
    } else {
        None
    };
    let start = std::time::Instant::now();
    if a.microgeometry || a.surface.height_map.is_some() {
        let settings = a.gonio.settings()?;
        let surface = super::microgeometry::build_surface(ndf.name(), a.alpha, &a.surface)?;
        let facets = [fresnel[0], fresnel[1], fresnel[2]];
        let m = super::microgeometry::measure_with_progress(&surface, &facets, &settings)?;
        let table = super::microgeometry::measured_table(&m);
        let seconds = start.elapsed().as_secs_f64();
        let microgeometry = serde_json::json!({
            "surface": surface.description,
            "settings": settings,
            "rays_per_incident_bin": m.rays_per_bin,
            "estimated_relative_error": m.relative_error(),
            "truncated_rays": m.truncated,
            "lost_rays": m.lost,
            "measurement_seconds": m.seconds,
            "method": "virtual gonioreflectometer (src/microgeometry/gonioreflectometer.rs): binned in theta_i, theta_o, |phi_o - phi_i|, reciprocity-symmetrised, interpolated trilinearly between cell centres to the MERL cells",
        });
        let model = serde_json::json!({"ndf": ndf.name(), "alpha": a.alpha, "fresnel": "exact conductor per facet", "eta_rgb": etas.iter().map(|e| [e.re, e.im]).collect::<Vec<_>>(), "material": a.material, "microgeometry": microgeometry});
        return write_table(&table, &a.out, ext, &json_path, model, seconds);
    }
    let conductors: Vec<RoughConductor> = fresnel
        .iter()
        .map(|&f| RoughConductor::new(ndf, masking, f))
        .collect();
    let table = match &energy {
        None => merl::microfacet_table(&ndf, masking, [fresnel[0], fresnel[1], fresnel[2]]),
        Some(e) => {
            let comp: Vec<CompensatedConductor> = conductors
                .iter()
                .map(|&b| CompensatedConductor::new(b, e))
                .collect::<Result<_, _>>()?;
            MerlBrdf::from_fn(|wi, wo| [0, 1, 2].map(|k| comp[k].f(wo, wi)))
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let model = serde_json::json!({"ndf": ndf.name(), "alpha": a.alpha, "masking": masking.name(), "fresnel": "exact conductor", "eta_rgb": etas.iter().map(|e| [e.re, e.im]).collect::<Vec<_>>(), "material": a.material, "compensated": a.compensate});
    write_table(&table, &a.out, ext, &json_path, model, seconds)
}

/// Write a MERL-layout table (`.binary` or `.exr`) and its JSON description.
fn write_table(
    table: &microscatter::bsdf::MerlBrdf,
    out: &std::path::Path,
    ext: &str,
    json_path: &std::path::Path,
    model: serde_json::Value,
    seconds: f64,
) -> CliResult {
    if ext == "binary" {
        std::fs::write(out, table.to_bytes())
            .map_err(|e| format!("writing {}: {e}", out.display()))?;
    } else {
        write_exr(table, out)?;
    }
    let description = serde_json::json!({
        "generator": {"name": "microscatter", "version": env!("CARGO_PKG_VERSION")},
        "layout": "MERL isotropic BRDF: 90 theta_h x 90 theta_d x 180 phi_d cells (Matusik et al. 2003), RGB, per sr; theta_h index = floor(90 sqrt(theta_h / (pi/2))), theta_d = floor(90 theta_d / (pi/2)), phi_d = floor(180 phi_d / pi) with phi_d folded into [0, pi); values at cell centres in index space",
        "file": out.display().to_string(),
        "format": if ext == "binary" { "MERL .binary (values divided by 1/1500, 1.15/1500, 1.66/1500 per channel)" } else { "OpenEXR RGB float32, 180 x 8100: x = phi_d cell, y = theta_d cell + 90 theta_h cell; values unscaled" },
        "model": model,
        "seconds": seconds,
    });
    std::fs::write(
        json_path,
        serde_json::to_string_pretty(&description).map_err(|e| e.to_string())? + "\n",
    )
    .map_err(|e| format!("writing {}: {e}", json_path.display()))?;
    eprintln!(
        "wrote {} and {} ({:.3} s)",
        out.display(),
        json_path.display(),
        seconds
    );
    Ok(())
}

/// The committed height-correlated energy table of `ndf` (`ggx`, else Beckmann),
/// embedded in the program.
pub fn committed_energy_table(ndf: &str) -> Result<EnergyTable, String> {
    let (path, text) = match ndf {
        "ggx" => (
            "tables/energy/ggx_height_correlated.json",
            include_str!("../../../tables/energy/ggx_height_correlated.json"),
        ),
        _ => (
            "tables/energy/beckmann_height_correlated.json",
            include_str!("../../../tables/energy/beckmann_height_correlated.json"),
        ),
    };
    serde_json::from_str(text).map_err(|e| format!("{path}: {e}"))
}

/// The conductor index per RGB channel from `--n`/`--k` (all channels) or a built-in
/// `--material` at the RGB band centres; `None` when neither is given.
pub fn conductor_etas(
    n: Option<f64>,
    k: Option<f64>,
    material: Option<&str>,
) -> Result<Option<[Complex64; 3]>, String> {
    match (material, n) {
        (Some(name), _) => IndexSpectrum::builtin(name)
            .and_then(|spectrum| spectrum.at_rgb_band_centres())
            .map(Some)
            .map_err(|e| e.to_string()),
        (None, Some(n)) => Ok(Some([Complex64::new(n, k.unwrap_or(0.0)); 3])),
        (None, None) if k.is_some() => Err("--k needs --n".into()),
        (None, None) => Ok(None),
    }
}

fn write_exr(table: &microscatter::bsdf::MerlBrdf, path: &std::path::Path) -> CliResult {
    use microscatter::bsdf::merl::{PHI_D_RES, THETA_D_RES, THETA_H_RES};
    let (r, g, b) = (table.values(0), table.values(1), table.values(2));
    exr::prelude::write_rgb_file(path, PHI_D_RES, THETA_D_RES * THETA_H_RES, |x, y| {
        let i = x + PHI_D_RES * y;
        (r[i] as f32, g[i] as f32, b[i] as f32)
    })
    .map_err(|e| format!("writing {}: {e}", path.display()))
}

#[derive(Args)]
struct EnergyArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Tabulate the rough dielectric (energy albedo R + eta'^2 T, both sides: light
    /// entering and leaving the denser medium) instead of the rough mirror.
    #[arg(long)]
    dielectric: bool,
    /// Relative indices n_dense / n_thin of the dielectric table: MIN,MAX with
    /// 1 < MIN < MAX <= 10 (default 1.1,3).
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    eta_range: Option<Vec<f64>>,
    /// Index nodes of the dielectric table (uniform in ((eta - 1)/(MAX - 1))^(1/4);
    /// default 12).
    #[arg(long)]
    n_eta: Option<usize>,
    /// Roughness nodes, uniform in sqrt(alpha) on [0, 1] (default 48; dielectric 24).
    #[arg(long)]
    n_alpha: Option<usize>,
    /// Cosine nodes per row, graded towards grazing (and, leaving a dielectric, the
    /// critical angle) (default 48; dielectric 32).
    #[arg(long)]
    n_mu: Option<usize>,
    /// Output file (JSON). Not overwritten unless written by microscatter.
    #[arg(long)]
    out: std::path::PathBuf,
}

/// A grid size from the command line, in [4, 1024] (the cubic stencil has 4 nodes).
fn grid_size(flag: &str, value: Option<usize>, default: usize) -> Result<usize, String> {
    let n = value.unwrap_or(default);
    if (4..=1024).contains(&n) {
        Ok(n)
    } else {
        Err(format!(
            "{flag} {n}: a table needs 4 to 1024 nodes per axis (cubic interpolation)"
        ))
    }
}

fn run_energy(a: EnergyArgs) -> CliResult {
    use microscatter::bsdf::compensation::DielectricTableSpec;
    use microscatter::bsdf::DielectricEnergyTable;
    let masking = a.model.masking()?;
    Ndf::from_name(&a.model.ndf, 0.5, 0.5).map_err(|e| format!("--ndf: {e}"))?;
    if !a.dielectric {
        for (flag, given) in [
            ("--eta-range", a.eta_range.is_some()),
            ("--n-eta", a.n_eta.is_some()),
        ] {
            if given {
                return Err(format!("{flag} applies to --dielectric tables only"));
            }
        }
    }
    let (n_alpha, n_mu) = if a.dielectric { (24, 32) } else { (48, 48) };
    let n_alpha = grid_size("--n-alpha", a.n_alpha, n_alpha)?;
    let n_mu = grid_size("--n-mu", a.n_mu, n_mu)?;
    super::medium::check_overwrite(&a.out, false)?;
    let start = std::time::Instant::now();
    let (text, summary) = if a.dielectric {
        let eta_range = match a.eta_range.as_deref() {
            None => [1.1, 3.0],
            Some(&[lo, hi]) if lo > 1.0 && lo < hi && hi <= 10.0 => [lo, hi],
            Some(v) => {
                return Err(format!(
                    "--eta-range {v:?}: give MIN,MAX with 1 < MIN < MAX <= 10 (relative \
                     indices n_dense / n_thin, e.g. 1.1,3)"
                ))
            }
        };
        let spec = DielectricTableSpec {
            ndf: a.model.ndf.clone(),
            masking,
            eta_range,
            n_eta: grid_size("--n-eta", a.n_eta, 12)?,
            n_alpha,
            n_mu,
            ..Default::default()
        };
        let table = DielectricEnergyTable::compute(&spec).map_err(|e| e.to_string())?;
        let summary = format!(
            "{} x {} x {} x 2 sides, eta {}..{}; quadrature error <= {:.1e}, interpolation \
             error entering {:.1e}, leaving {:.1e}",
            spec.n_eta,
            n_alpha,
            n_mu,
            eta_range[0],
            eta_range[1],
            table.quadrature_error,
            table.interpolation_error_enter,
            table.interpolation_error_exit
        );
        (
            serde_json::to_string(&table).map_err(|e| e.to_string())?,
            summary,
        )
    } else {
        let table = EnergyTable::compute(&a.model.ndf, masking, n_alpha, n_mu)
            .map_err(|e| e.to_string())?;
        let summary = format!(
            "{n_alpha} x {n_mu}; quadrature error <= {:.1e}, interpolation error {:.1e}",
            table.quadrature_error, table.interpolation_error
        );
        (
            serde_json::to_string(&table).map_err(|e| e.to_string())?,
            summary,
        )
    };
    std::fs::write(&a.out, text + "\n").map_err(|e| format!("writing {}: {e}", a.out.display()))?;
    eprintln!(
        "wrote {} ({summary}; {:.2} s)",
        a.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The microfacet model options shared by `albedo` and `energy`.
#[derive(Args)]
struct ModelArgs {
    /// Normal distribution: ggx or beckmann.
    #[arg(long, default_value = "ggx")]
    ndf: String,
    /// Masking-shadowing: height-correlated or separable.
    #[arg(long, default_value = "height-correlated")]
    masking: String,
}

impl ModelArgs {
    fn masking(&self) -> Result<Masking, String> {
        parse_masking(&self.masking)
    }
}

fn parse_masking(text: &str) -> Result<Masking, String> {
    text.parse().map_err(|e| format!("--masking {text:?}: {e}"))
}

#[derive(Args)]
struct AlbedoArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Roughness values (isotropic alpha), comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    alpha: Vec<f64>,
    /// Cosines of the incidence angle, comma-separated, in (0, 1].
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    mu: Vec<f64>,
    /// Print a JSON array of {"ndf", "masking", "alpha", "mu", "albedo"} rows.
    #[arg(long)]
    json: bool,
}

/// One row of `brdf albedo --json`.
#[derive(Serialize)]
struct AlbedoRow {
    ndf: String,
    masking: String,
    alpha: f64,
    mu: f64,
    albedo: f64,
    /// Estimated absolute error of `albedo`.
    error: f64,
}

fn run_albedo(a: AlbedoArgs) -> CliResult {
    let masking = a.model.masking()?;
    for &mu in &a.mu {
        if !(mu > 0.0 && mu <= 1.0) {
            return Err(format!(
                "--mu {mu}: the cosine of incidence must lie in (0, 1]"
            ));
        }
    }
    let mut rows = Vec::new();
    for &alpha in &a.alpha {
        let ndf = Ndf::from_name(&a.model.ndf, alpha, alpha)
            .map_err(|e| format!("--ndf/--alpha: {e}"))?;
        for &mu in &a.mu {
            let e = directional_albedo(&ndf, masking, mu).map_err(|e| format!("--mu {mu}: {e}"))?;
            rows.push(AlbedoRow {
                ndf: ndf.name().to_string(),
                masking: masking.name().to_string(),
                alpha,
                mu,
                albedo: e.value,
                error: e.error,
            });
        }
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        serde_json::to_writer(&mut out, &rows).map_err(|e| e.to_string())?;
        writeln!(out).map_err(|e| e.to_string())
    } else {
        writeln!(
            out,
            "{:<9} {:<18} {:>8} {:>8} {:>12} {:>9}",
            "ndf", "masking", "alpha", "mu", "albedo", "error"
        )
        .map_err(|e| e.to_string())?;
        for r in &rows {
            writeln!(
                out,
                "{:<9} {:<18} {:>8} {:>8} {:>12.9} {:>9.1e}",
                r.ndf, r.masking, r.alpha, r.mu, r.albedo, r.error
            )
            .map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

#[derive(Args)]
struct FresnelArgs {
    /// Real part n of the far side's index n + ik relative to the incident side
    /// (k = 0 and n < 1: light inside a dielectric, e.g. 0.6667 from glass to air).
    #[arg(long, allow_hyphen_values = true)]
    n: Option<f64>,
    /// Imaginary part k >= 0 (absorbing) of the relative index; default 0.
    #[arg(long, allow_hyphen_values = true)]
    k: Option<f64>,
    /// A built-in material as the far side, with vacuum on the incident side, instead of
    /// --n/--k: gold, silver, copper, aluminium (tables/ior) or a medium constituent
    /// (water, ice, quartz, ...). Needs --wavelength-nm.
    #[arg(long, conflicts_with_all = ["n", "k"])]
    material: Option<String>,
    /// Vacuum wavelength in nm at which to look up --material.
    #[arg(long, allow_hyphen_values = true)]
    wavelength_nm: Option<f64>,
    /// Angles of incidence in degrees from the surface normal, in [0, 90], e.g. 0,45,80.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true
    )]
    theta_deg: Vec<f64>,
    /// Print a JSON array of {"theta_deg", "r", "rs", "rp"} instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: BrdfArgs) -> CliResult {
    match args.command {
        BrdfCommand::Fresnel(a) => run_fresnel(a),
        BrdfCommand::Albedo(a) => run_albedo(a),
        BrdfCommand::Energy(a) => run_energy(a),
        BrdfCommand::Table(a) => run_table(a),
        BrdfCommand::Surface(a) => super::microgeometry::run_surface(a),
        BrdfCommand::Measure(a) => super::microgeometry::run_measure(a),
    }
}

/// The relative index from the options, and a description of where it came from.
fn relative_index(a: &FresnelArgs) -> Result<(Complex64, String), String> {
    match (&a.material, a.n) {
        (Some(name), _) => {
            let Some(w) = a.wavelength_nm else {
                return Err(format!("--material {name} needs --wavelength-nm"));
            };
            let spectrum = IndexSpectrum::builtin(name).map_err(|e| e.to_string())?;
            let m = spectrum.at(w).map_err(|e| e.to_string())?;
            Ok((m, format!("{name} at {w} nm, incident side vacuum")))
        }
        (None, Some(n)) => {
            if a.wavelength_nm.is_some() {
                return Err("--wavelength-nm applies to --material only".into());
            }
            if !(n.is_finite() && n > 0.0) {
                return Err(format!(
                    "--n is {n}, but the real part of the relative index must be a number > 0"
                ));
            }
            let k = a.k.unwrap_or(0.0);
            if !k.is_finite() {
                return Err(format!("--k is {k}, but it must be a finite number >= 0"));
            }
            if k < 0.0 {
                return Err(format!(
                    "--k is {k}, but it must be >= 0: microscatter writes the index n + ik \
                     with k >= 0 absorbing; if your data use n - ik, flip the sign of k"
                ));
            }
            // + 0.0 turns a written -0 into 0.
            Ok((Complex64::new(n, k + 0.0), "given".to_string()))
        }
        (None, None) if a.k.is_some() => Err("--k needs --n (the real part)".into()),
        (None, None) => Err("give --n N (and --k K) or --material NAME --wavelength-nm W".into()),
    }
}

/// `cos theta` of an angle in degrees, exactly 0 at 90 degrees.
fn cos_deg(theta_deg: f64) -> f64 {
    if theta_deg == 90.0 {
        0.0
    } else {
        theta_deg.to_radians().cos()
    }
}

fn run_fresnel(a: FresnelArgs) -> CliResult {
    let (eta, source) = relative_index(&a)?;
    for &t in &a.theta_deg {
        if !(0.0..=90.0).contains(&t) {
            return Err(format!(
                "--theta-deg {t} is outside [0, 90] (degrees of incidence from the normal)"
            ));
        }
    }
    let rows: Vec<(f64, fresnel::FresnelTerms)> = a
        .theta_deg
        .iter()
        .map(|&t| (t, fresnel::exact(cos_deg(t), eta)))
        .collect();

    let mut out = std::io::stdout().lock();
    let io = |e: std::io::Error| e.to_string();
    if a.json {
        let doc: Vec<_> = rows
            .iter()
            .map(|&(theta_deg, f)| FresnelRow {
                theta_deg,
                r: f.r,
                rs: f.rs,
                rp: f.rp,
            })
            .collect();
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        return writeln!(out, "{text}").map_err(io);
    }

    let kind = if eta.im > 0.0 {
        "absorbing".to_string()
    } else if eta.re < 1.0 {
        format!(
            "dielectric, from the denser side: total internal reflection beyond {:.4} deg",
            eta.re.asin().to_degrees()
        )
    } else {
        format!(
            "dielectric, Brewster angle {:.4} deg",
            eta.re.atan().to_degrees()
        )
    };
    writeln!(
        out,
        "Fresnel reflectance, relative index n + ik = {} + {}i ({source}; {kind})",
        eta.re, eta.im
    )
    .map_err(io)?;
    writeln!(
        out,
        "{:>10} {:>12} {:>12} {:>12} {:>12}",
        "theta_deg", "R", "R_s", "R_p", "theta_t_deg"
    )
    .map_err(io)?;
    for (t, f) in &rows {
        let refracted = match f.cos_theta_t {
            Some(c) => format!("{:.4}", c.clamp(0.0, 1.0).acos().to_degrees()),
            None if eta.im == 0.0 => "TIR".to_string(),
            None => "-".to_string(),
        };
        writeln!(
            out,
            "{t:>10.4} {:>12.8} {:>12.8} {:>12.8} {refracted:>12}",
            f.r, f.rs, f.rp
        )
        .map_err(io)?;
    }
    Ok(())
}
