//! The renderer's materials (`renderer/src/materials`) against their contracts, every
//! type built through `Material::from_description` as a scene builds it:
//!
//! - **eval/pdf consistency**: `sample().f == eval(wo, wi)` and `sample().pdf ==
//!   pdf(wo, wi)` (relative 1e-9) for every non-delta lobe; delta lobes have eval and
//!   pdf 0;
//! - **chi-square** of every sampler against its pdf (the library harness,
//!   `microscatter::sampling::ChiSquareTest`), hemisphere for reflection, sphere for
//!   transmission and for the back of a twosided surface, with a negative control;
//! - **white furnace**: the Monte Carlo albedo (mean sample weight) is `<= 1` in every
//!   channel and `== 1` where energy is conserved (perfect mirror, dielectric energy,
//!   compensated white conductor and dielectric), within a tolerance of 5 standard
//!   errors of the mean (plus the energy table's interpolation error where one is used):
//!   a one-sided 5-sigma check fails a correct material with probability 3e-7;
//! - **agreement with the library's scalar BSDFs** per channel (the factored
//!   per-channel conductor, the compensation);
//! - **one-sidedness** and `twosided`;
//! - **errors** that name the field and the value.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use glam::DVec3;
use microscatter::bsdf::{self, Bsdf, CompensatedConductor, CompensatedDielectric, MerlBrdf};
use microscatter::colorimetry::rgb_band_centres_nm;
use microscatter::fresnel::{self, Fresnel};
use microscatter::medium::IndexSpectrum;
use microscatter::microfacet::{Beckmann, Ggx, Masking, Ndf};
use microscatter::sampling::{
    spherical_coords, spherical_direction, ChiSquareResult, ChiSquareTest, Domain, Pcg32,
    SphericalCoords,
};
use num_complex::Complex64;

use microscatter_render::materials::{
    conductor_energy_table, dielectric_energy_table, Material, MaterialSample,
};
use microscatter_render::scene::{
    ColorValue, ConductorIndex, DistributionName, MaterialDescription, SceneError,
};
use microscatter_render::Spectrum;

// ---------------------------------------------------------------------------------------
// Directions, descriptions and the materials under test

/// The unit direction at polar angle `theta_deg` from +z, azimuth `phi_deg`.
fn direction(theta_deg: f64, phi_deg: f64) -> DVec3 {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
}

/// The same angle measured from -z (behind the surface, inside a dielectric).
fn below(theta_deg: f64, phi_deg: f64) -> DVec3 {
    mirror(direction(theta_deg, phi_deg))
}

fn mirror(w: DVec3) -> DVec3 {
    DVec3::new(w.x, w.y, -w.z)
}

const GLASS: f64 = 1.5;
const ALBEDO: [f64; 3] = [0.2, 0.5, 0.8];

fn diffuse_desc(rgb: [f64; 3]) -> MaterialDescription {
    MaterialDescription::Diffuse {
        reflectance: ColorValue::Rgb(rgb),
    }
}

fn metal(name: Option<&str>) -> ConductorIndex {
    ConductorIndex {
        metal: name.map(str::to_string),
        eta: None,
        k: None,
    }
}

fn rough_conductor_desc(
    alpha: f64,
    distribution: DistributionName,
    metal_name: Option<&str>,
    compensate: bool,
) -> MaterialDescription {
    MaterialDescription::RoughConductor {
        alpha,
        distribution,
        index: metal(metal_name),
        compensate,
    }
}

fn rough_dielectric_desc(
    alpha: f64,
    distribution: DistributionName,
    compensate: bool,
) -> MaterialDescription {
    MaterialDescription::RoughDielectric {
        alpha,
        distribution,
        int_ior: GLASS,
        ext_ior: 1.0,
        compensate,
    }
}

fn build(desc: &MaterialDescription) -> Material {
    Material::from_description(desc, Path::new(".")).unwrap_or_else(|e| panic!("{desc:?}: {e}"))
}

fn build_err(desc: &MaterialDescription) -> SceneError {
    match Material::from_description(desc, Path::new(".")) {
        Ok(m) => panic!("{desc:?} built as {}", m.type_name()),
        Err(e) => e,
    }
}

/// Gold's index at the RGB band centres (as the materials take it).
fn gold_etas() -> [Complex64; 3] {
    let spectrum = IndexSpectrum::builtin("gold").unwrap();
    rgb_band_centres_nm().map(|w| spectrum.at(w).unwrap())
}

fn ndf(distribution: DistributionName, alpha: f64) -> Ndf {
    match distribution {
        DistributionName::Ggx => Ndf::from(Ggx::new(alpha, alpha).unwrap()),
        DistributionName::Beckmann => Ndf::from(Beckmann::new(alpha, alpha).unwrap()),
    }
}

/// A scratch directory of this test process.
fn scratch_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "microscatter-materials-{}-{tag}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Write `table` to a scratch file, build the material from a description naming it
/// relative to the scene directory, and delete the file (the material keeps the table).
fn merl_material(tag: &str, table: &MerlBrdf) -> Material {
    let dir = scratch_dir(tag);
    std::fs::write(dir.join("table.binary"), table.to_bytes()).unwrap();
    let desc = MaterialDescription::Merl {
        path: PathBuf::from("table.binary"),
    };
    let m = Material::from_description(&desc, &dir);
    std::fs::remove_dir_all(&dir).unwrap();
    m.unwrap()
}

/// MERL table of a Lambertian with albedo [`ALBEDO`] (generated once per process).
fn merl_lambertian() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| {
        merl_material(
            "lambertian",
            &MerlBrdf::from_fn(|_, _| ALBEDO.map(|a| a / PI)),
        )
    })
}

/// MERL table of a GGX gold conductor of roughness `alpha`, the library's scalar BSDF
/// per channel.
fn merl_ggx_gold(tag: &str, alpha: f64) -> Material {
    let lobes = gold_etas().map(|eta| {
        bsdf::RoughConductor::new(
            ndf(DistributionName::Ggx, alpha),
            Masking::HeightCorrelated,
            Fresnel::conductor(eta).unwrap(),
        )
    });
    merl_material(tag, &MerlBrdf::from_fn(|wi, wo| lobes.map(|l| l.f(wo, wi))))
}

/// MERL table of a GGX (alpha 0.3) gold conductor (generated once per process).
fn merl_gold() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| merl_ggx_gold("gold", 0.3))
}

/// A material with a density, and the incident directions it is tested at.
struct Case {
    name: &'static str,
    material: Material,
    wos: Vec<DVec3>,
    /// Samples on both sides (transmission, or the back of a twosided surface): the
    /// chi-square runs on the sphere.
    sphere: bool,
}

/// Every non-delta material type, each with three or four incident directions.
fn cases() -> Vec<Case> {
    use DistributionName::{Beckmann as B, Ggx as G};
    let front = || {
        vec![
            direction(0.0, 0.0),
            direction(45.0, 30.0),
            direction(80.0, 200.0),
        ]
    };
    // Outside at normal and oblique incidence; inside below and beyond the critical
    // angle of glass (41.8 degrees).
    let both = || {
        vec![
            direction(0.0, 0.0),
            direction(60.0, 30.0),
            below(30.0, 100.0),
            below(60.0, 250.0),
        ]
    };
    let reflect = |name, desc: MaterialDescription| Case {
        name,
        material: build(&desc),
        wos: front(),
        sphere: false,
    };
    let transmit = |name, desc: MaterialDescription| Case {
        name,
        material: build(&desc),
        wos: both(),
        sphere: true,
    };
    vec![
        reflect("diffuse", diffuse_desc(ALBEDO)),
        reflect(
            "rough_conductor ggx gold",
            rough_conductor_desc(0.3, G, Some("gold"), false),
        ),
        reflect(
            "rough_conductor beckmann gold",
            rough_conductor_desc(0.3, B, Some("gold"), false),
        ),
        reflect(
            "rough_conductor ggx gold compensated",
            rough_conductor_desc(0.3, G, Some("gold"), true),
        ),
        reflect(
            "rough_conductor beckmann mirror compensated",
            rough_conductor_desc(0.5, B, None, true),
        ),
        transmit("rough_dielectric ggx", rough_dielectric_desc(0.3, G, false)),
        transmit(
            "rough_dielectric beckmann",
            rough_dielectric_desc(0.3, B, false),
        ),
        transmit(
            "rough_dielectric ggx compensated",
            rough_dielectric_desc(0.3, G, true),
        ),
        Case {
            name: "merl lambertian",
            material: merl_lambertian().clone(),
            wos: front(),
            sphere: false,
        },
        Case {
            name: "merl ggx gold",
            material: merl_gold().clone(),
            wos: front(),
            sphere: false,
        },
        Case {
            name: "twosided diffuse from the back",
            material: build(&MaterialDescription::Twosided {
                material: Box::new(diffuse_desc(ALBEDO)),
            }),
            wos: vec![below(0.0, 0.0), below(45.0, 30.0), below(80.0, 200.0)],
            sphere: true,
        },
    ]
}

/// Relative agreement `|a - b| <= tol max(|a|, |b|)` (exact for zeros).
fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs())
}

fn close_spectrum(a: Spectrum, b: Spectrum, tol: f64) -> bool {
    (0..3).all(|c| close(a[c], b[c], tol))
}

// ---------------------------------------------------------------------------------------
// eval/pdf consistency

#[test]
fn sample_agrees_with_eval_and_pdf() {
    let us = [0.0, 1e-12, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0 - f64::EPSILON];
    for case in cases() {
        let m = &case.material;
        for &wo in &case.wos {
            let mut checked = 0;
            for &a in &us {
                for &b in &us {
                    for u_lobe in [0.02, 0.3, 0.6, 0.97] {
                        let Some(s) = m.sample(wo, u_lobe, [a, b]) else {
                            continue;
                        };
                        let ctx = format!("{} wo {wo:?} u ({u_lobe}, {a}, {b}): {s:?}", case.name);
                        assert!(
                            s.f.is_finite() && s.pdf.is_finite() && s.wi.is_finite(),
                            "{ctx}"
                        );
                        assert!((s.wi.length() - 1.0).abs() < 1e-12, "{ctx}");
                        assert!(!s.lobe.is_specular(), "{ctx}");
                        let (f, pdf) = (m.eval(wo, s.wi), m.pdf(wo, s.wi));
                        assert!(close_spectrum(f, s.f, 1e-9), "{ctx}: eval {f:?}");
                        assert!(close(pdf, s.pdf, 1e-9), "{ctx}: pdf {pdf}");
                        assert!(s.pdf > 0.0, "{ctx}");
                        // The lobe says which side wi is on; eta is 1 for reflection.
                        assert_eq!(s.lobe.is_transmission(), wo.z * s.wi.z < 0.0, "{ctx}");
                        if !s.lobe.is_transmission() {
                            assert_eq!(s.eta, 1.0, "{ctx}");
                        }
                        checked += 1;
                    }
                }
            }
            assert!(checked >= 50, "{}: only {checked} samples", case.name);
        }
    }
}

#[test]
fn delta_lobes_have_no_density() {
    let deltas = [
        (
            "dielectric",
            MaterialDescription::Dielectric {
                int_ior: GLASS,
                ext_ior: 1.0,
            },
        ),
        (
            "conductor none",
            MaterialDescription::Conductor { index: metal(None) },
        ),
        (
            "conductor gold",
            MaterialDescription::Conductor {
                index: metal(Some("gold")),
            },
        ),
    ];
    for (name, desc) in deltas {
        let m = build(&desc);
        assert!(m.is_specular(), "{name}");
        for wo in [
            direction(0.0, 0.0),
            direction(50.0, 20.0),
            below(30.0, 70.0),
        ] {
            for u_lobe in [0.01, 0.5, 0.99] {
                let Some(s) = m.sample(wo, u_lobe, [0.3, 0.6]) else {
                    assert!(wo.z < 0.0 && name.starts_with("conductor"), "{name} {wo:?}");
                    continue;
                };
                assert!(s.lobe.is_specular(), "{name}: {s:?}");
                assert_eq!(m.eval(wo, s.wi), Spectrum::ZERO, "{name}");
                assert_eq!(m.pdf(wo, s.wi), 0.0, "{name}");
                assert!((s.wi.length() - 1.0).abs() < 1e-12, "{name}: {s:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Chi-square

/// Chi-square tests in this file, for the Sidak correction: the chance that a correct
/// set of samplers fails any of them is 0.01.
const CHI_SQUARE_TESTS: usize = 37;

/// 1e6 samples of `m.sample(wo, ..)` in 30 x 24 cells (uniform in cos theta) against
/// `m.pdf(wo, ..)`; delta samples count as missing.
fn chi_square(
    m: &Material,
    wo: DVec3,
    domain: Domain,
    pdf: impl Fn(DVec3) -> f64,
    seed: u64,
    quadrature: (f64, usize),
) -> ChiSquareResult {
    let mut lobe_rng = Pcg32::new(seed, 99);
    ChiSquareTest::new(30, 24)
        .with_domain(domain)
        .with_quadrature(quadrature.0, quadrature.1)
        .with_significance(0.01)
        .with_test_count(CHI_SQUARE_TESTS)
        .run(
            |u| {
                let s = m.sample(wo, lobe_rng.next_f64(), u)?;
                (!s.lobe.is_specular()).then(|| spherical_coords(s.wi))
            },
            |mu, phi| pdf(spherical_direction(SphericalCoords { cos_theta: mu, phi })),
            1_000_000,
            seed,
        )
}

/// One test per case and incident direction (36 in all).
fn chi_square_cases(filter: impl Fn(&Case) -> bool, seed: u64) {
    for (i, case) in cases().iter().filter(|c| filter(c)).enumerate() {
        let domain = if case.sphere {
            Domain::Sphere
        } else {
            Domain::Hemisphere
        };
        for (j, &wo) in case.wos.iter().enumerate() {
            let m = &case.material;
            // The MERL sampler's density is piecewise constant in the half vector.
            let tolerance = if case.name.starts_with("merl") {
                (1e-5, 32)
            } else {
                (1e-9, 512)
            };
            let result = chi_square(
                m,
                wo,
                domain,
                |wi| m.pdf(wo, wi),
                seed + 10 * i as u64 + j as u64,
                tolerance,
            );
            assert!(result.passed(), "{} wo = {wo:?}: {result}", case.name);
        }
    }
}

#[test]
fn chi_square_of_reflection_samplers() {
    chi_square_cases(|c| !c.sphere, 1000);
}

#[test]
fn chi_square_of_two_sided_samplers() {
    chi_square_cases(|c| c.sphere && c.name.starts_with("twosided"), 2000);
}

#[test]
fn chi_square_of_rough_dielectric_samplers() {
    chi_square_cases(|c| c.name.starts_with("rough_dielectric"), 3000);
}

#[test]
fn chi_square_detects_a_wrong_pdf() {
    // Negative control: the GGX 0.3 sampler against the pdf of GGX 0.35 must fail.
    let m = build(&rough_conductor_desc(
        0.3,
        DistributionName::Ggx,
        None,
        false,
    ));
    let wrong = build(&rough_conductor_desc(
        0.35,
        DistributionName::Ggx,
        None,
        false,
    ));
    let wo = direction(45.0, 30.0);
    let result = chi_square(
        &m,
        wo,
        Domain::Hemisphere,
        |wi| wrong.pdf(wo, wi),
        4000,
        (1e-9, 512),
    );
    assert!(!result.passed(), "{result}");
    // And with the looser quadrature of the MERL cases: the tabulated sampler of the
    // GGX 0.3 table against the cosine density it replaced.
    let m = merl_gold();
    let result = chi_square(
        m,
        wo,
        Domain::Hemisphere,
        |wi| wi.z.max(0.0) / PI,
        4001,
        (1e-5, 32),
    );
    assert!(!result.passed(), "{result}");
}

// ---------------------------------------------------------------------------------------
// White furnace

/// Monte Carlo albedo from `wo`: the mean sample weight (radiance) and the mean energy
/// (transmission weights times `eta'^2`), with their standard errors, per channel.
struct Albedo {
    radiance: [f64; 3],
    radiance_se: [f64; 3],
    energy: [f64; 3],
    energy_se: [f64; 3],
}

fn albedo(m: &Material, wo: DVec3, n: usize, seed: u64) -> Albedo {
    let mut rng = Pcg32::new(seed, 7);
    let (mut s_r, mut s_r2, mut s_e, mut s_e2) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
    for _ in 0..n {
        let u_lobe = rng.next_f64();
        let u = rng.next_2d();
        let (w, e) = match m.sample(wo, u_lobe, u) {
            Some(s) => {
                let w = s.weight();
                let scale = if s.lobe.is_transmission() {
                    s.eta * s.eta
                } else {
                    1.0
                };
                (w, w * scale)
            }
            None => (Spectrum::ZERO, Spectrum::ZERO),
        };
        for c in 0..3 {
            s_r[c] += w[c];
            s_r2[c] += w[c] * w[c];
            s_e[c] += e[c];
            s_e2[c] += e[c] * e[c];
        }
    }
    let nf = n as f64;
    let mean = |s: [f64; 3]| s.map(|v| v / nf);
    let se = |s: [f64; 3], s2: [f64; 3]| {
        std::array::from_fn(|c| {
            let m = s[c] / nf;
            ((s2[c] / nf - m * m).max(0.0) / (nf - 1.0)).sqrt()
        })
    };
    Albedo {
        radiance: mean(s_r),
        radiance_se: se(s_r, s_r2),
        energy: mean(s_e),
        energy_se: se(s_e, s_e2),
    }
}

/// Samples per furnace estimate: standard errors ~1e-4 for the glossy lobes.
const FURNACE_SAMPLES: usize = 1_000_000;

/// `mean <= 1 + 5 se` in every channel.
fn assert_at_most_one(name: &str, wo: DVec3, mean: [f64; 3], se: [f64; 3]) {
    for c in 0..3 {
        assert!(
            mean[c] <= 1.0 + 5.0 * se[c],
            "{name} wo {wo:?} channel {c}: albedo {} +- {}",
            mean[c],
            se[c]
        );
    }
}

/// `|mean - 1| <= 5 se + table_error` in every channel.
fn assert_one(name: &str, wo: DVec3, mean: [f64; 3], se: [f64; 3], table_error: f64) {
    for c in 0..3 {
        assert!(
            (mean[c] - 1.0).abs() <= 5.0 * se[c] + table_error,
            "{name} wo {wo:?} channel {c}: albedo {} +- {} (table error {table_error})",
            mean[c],
            se[c]
        );
    }
}

#[test]
fn no_material_creates_energy() {
    for (i, case) in cases().iter().enumerate() {
        for (j, &wo) in case.wos.iter().enumerate() {
            let a = albedo(
                &case.material,
                wo,
                FURNACE_SAMPLES,
                100 + 10 * i as u64 + j as u64,
            );
            assert_at_most_one(case.name, wo, a.energy, a.energy_se);
            if !case.sphere {
                // Reflection only: the weights are the energy.
                assert_eq!(a.radiance, a.energy, "{}", case.name);
            }
        }
    }
}

#[test]
fn diffuse_albedo_is_its_reflectance() {
    // Every weight is exactly R (f = R/pi, pdf = cos/pi), so the mean is R to rounding.
    let m = build(&diffuse_desc(ALBEDO));
    for wo in [direction(0.0, 0.0), direction(70.0, 10.0)] {
        let mut rng = Pcg32::new(1, 1);
        for _ in 0..10_000 {
            let w = m
                .sample(wo, rng.next_f64(), rng.next_2d())
                .unwrap()
                .weight();
            assert!(close_spectrum(w, Spectrum(ALBEDO), 1e-14), "{w:?}");
        }
        let a = albedo(&m, wo, 100_000, 1);
        assert!(
            close_spectrum(Spectrum(a.radiance), Spectrum(ALBEDO), 1e-10),
            "{:?}",
            a.radiance
        );
    }
    // The MERL table of the same Lambertian: exact except in cells whose centre lies
    // below the horizon (stored 0), which the grazing directions reach.
    let merl = merl_lambertian();
    for wo in [direction(0.0, 0.0), direction(45.0, 10.0)] {
        let a = albedo(merl, wo, FURNACE_SAMPLES, 2);
        for (c, r) in ALBEDO.iter().enumerate() {
            let (mean, se) = (a.radiance[c], a.radiance_se[c]);
            // (1e-9: rounding of the sum of 1e6 equal weights.)
            assert!(mean <= r * (1.0 + 1e-9) + 5.0 * se, "{mean} +- {se}");
            assert!(mean >= 0.99 * r, "{mean} +- {se}");
        }
    }
}

#[test]
fn mirror_and_dielectric_conserve_energy_exactly() {
    let mirror = build(&MaterialDescription::Conductor { index: metal(None) });
    let glass = build(&MaterialDescription::Dielectric {
        int_ior: GLASS,
        ext_ior: 1.0,
    });
    for wo in [
        direction(0.0, 0.0),
        direction(60.0, 40.0),
        direction(89.0, 0.0),
    ] {
        let a = albedo(&mirror, wo, 10_000, 3);
        assert_eq!(a.radiance, [1.0; 3], "mirror {wo:?}");
    }
    // Energy R + eta'^2 T is 1 for every sample, from both sides (TIR beyond 41.8 deg).
    for wo in [
        direction(0.0, 0.0),
        direction(60.0, 40.0),
        below(20.0, 0.0),
        below(60.0, 0.0),
    ] {
        let a = albedo(&glass, wo, 100_000, 4);
        for c in 0..3 {
            assert!(
                (a.energy[c] - 1.0).abs() < 1e-12,
                "glass {wo:?}: {:?}",
                a.energy
            );
        }
        // The radiance albedo R + T / eta'^2: below 1 entering, above 1 leaving.
        let eta_p = if wo.z > 0.0 { GLASS } else { 1.0 / GLASS };
        let r = fresnel::dielectric(wo.z.abs(), eta_p).r;
        let expected = r + (1.0 - r) / (eta_p * eta_p);
        for c in 0..3 {
            assert!(
                (a.radiance[c] - expected).abs() <= 5.0 * a.radiance_se[c] + 1e-12,
                "glass {wo:?}: {} vs {expected}",
                a.radiance[c]
            );
        }
    }
}

#[test]
fn compensation_restores_the_white_furnace() {
    // Uncompensated, the white rough mirror loses energy to multiple scattering (a few
    // percent at alpha 0.8, grazing): the furnace can fail. Compensated it returns 1 to
    // the table's interpolation error (GGX 5.4e-6, Beckmann 3.4e-5: 1e-4 allowed).
    use DistributionName::{Beckmann as B, Ggx as G};
    for (distribution, alpha) in [(G, 0.8), (B, 0.5), (G, 0.2)] {
        let plain = build(&rough_conductor_desc(alpha, distribution, None, false));
        let compensated = build(&rough_conductor_desc(alpha, distribution, None, true));
        for (k, wo) in [
            direction(0.0, 0.0),
            direction(50.0, 0.0),
            direction(80.0, 0.0),
        ]
        .into_iter()
        .enumerate()
        {
            let name = format!("{distribution:?} {alpha}");
            let a = albedo(&compensated, wo, FURNACE_SAMPLES, 10 + k as u64);
            assert_one(&name, wo, a.radiance, a.radiance_se, 1e-4);
            if alpha == 0.8 && k == 2 {
                let p = albedo(&plain, wo, FURNACE_SAMPLES, 20);
                assert!(p.radiance[0] < 1.0 - 0.02, "{name}: {:?}", p.radiance);
            }
        }
    }
    // The compensated rough dielectric: energy 1 from both sides to the dielectric
    // table's accuracy (1e-3 stated in the library, 5.5e-5 measured).
    let glass = build(&rough_dielectric_desc(0.3, G, true));
    for (k, wo) in [
        direction(0.0, 0.0),
        direction(60.0, 0.0),
        below(30.0, 0.0),
        below(60.0, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let a = albedo(&glass, wo, FURNACE_SAMPLES, 30 + k as u64);
        assert_one(
            "compensated rough_dielectric",
            wo,
            a.energy,
            a.energy_se,
            1e-3,
        );
    }
}

// ---------------------------------------------------------------------------------------
// Agreement with the library's scalar models

/// Directions for pointwise comparisons: both in front, some grazing.
fn direction_pairs() -> Vec<(DVec3, DVec3)> {
    let mut pairs = Vec::new();
    for (a, b) in [
        (0.0, 10.0),
        (30.0, 40.0),
        (60.0, 60.0),
        (85.0, 20.0),
        (10.0, 89.0),
    ] {
        for phi in [0.0, 90.0, 180.0, 250.0] {
            pairs.push((direction(a, 0.0), direction(b, phi)));
        }
    }
    pairs
}

#[test]
fn rough_conductor_equals_the_library_per_channel() {
    use DistributionName::{Beckmann as B, Ggx as G};
    let etas = gold_etas();
    for distribution in [G, B] {
        let d = ndf(distribution, 0.3);
        let m = build(&rough_conductor_desc(
            0.3,
            distribution,
            Some("gold"),
            false,
        ));
        let mc = build(&rough_conductor_desc(0.3, distribution, Some("gold"), true));
        let table = conductor_energy_table(distribution).unwrap();
        for (c, eta) in etas.iter().enumerate() {
            let f = Fresnel::conductor(*eta).unwrap();
            let lib = bsdf::RoughConductor::new(d, Masking::HeightCorrelated, f);
            let lib_c = CompensatedConductor::new(lib, table).unwrap();
            for (wo, wi) in direction_pairs() {
                let ctx = format!("{distribution:?} channel {c} {wo:?} {wi:?}");
                assert!(close(m.eval(wo, wi)[c], lib.f(wo, wi), 1e-12), "{ctx}");
                assert!(close(m.pdf(wo, wi), lib.pdf(wo, wi), 1e-12), "{ctx}");
                assert!(close(mc.eval(wo, wi)[c], lib_c.f(wo, wi), 1e-9), "{ctx}");
                assert!(close(mc.pdf(wo, wi), lib_c.pdf(wo, wi), 1e-9), "{ctx}");
            }
        }
    }
}

#[test]
fn rough_conductor_shares_one_direction_across_channels() {
    // The direction and its density do not depend on the Fresnel term: gold samples
    // the same wi with the same pdf as the white mirror, weight F times the mirror's.
    for compensate in [false, true] {
        let gold = build(&rough_conductor_desc(
            0.3,
            DistributionName::Ggx,
            Some("gold"),
            compensate,
        ));
        let white = build(&rough_conductor_desc(
            0.3,
            DistributionName::Ggx,
            None,
            compensate,
        ));
        let wo = direction(40.0, 10.0);
        let mut rng = Pcg32::new(5, 5);
        for _ in 0..1000 {
            let (u_lobe, u) = (rng.next_f64(), rng.next_2d());
            let (g, w) = (gold.sample(wo, u_lobe, u), white.sample(wo, u_lobe, u));
            let (Some(g), Some(w)) = (g, w) else {
                assert_eq!(g.is_none(), w.is_none());
                continue;
            };
            assert_eq!(g.wi, w.wi);
            assert_eq!(g.pdf, w.pdf);
            for c in 0..3 {
                assert!(g.f[c] < w.f[c] && g.f[c] > 0.0, "{g:?} {w:?}");
            }
        }
    }
}

#[test]
fn rough_dielectric_equals_the_library() {
    let d = ndf(DistributionName::Ggx, 0.3);
    let lib = bsdf::RoughDielectric::new(d, Masking::HeightCorrelated, GLASS).unwrap();
    let lib_c = CompensatedDielectric::new(lib, dielectric_energy_table().unwrap()).unwrap();
    let m = build(&rough_dielectric_desc(0.3, DistributionName::Ggx, false));
    let mc = build(&rough_dielectric_desc(0.3, DistributionName::Ggx, true));
    for (wo, wi) in direction_pairs() {
        for (wo, wi) in [
            (wo, wi),
            (wo, mirror(wi)),
            (mirror(wo), wi),
            (mirror(wo), mirror(wi)),
        ] {
            assert_eq!(m.eval(wo, wi), Spectrum::splat(lib.f(wo, wi)));
            assert_eq!(m.pdf(wo, wi), lib.pdf(wo, wi));
            assert_eq!(mc.eval(wo, wi), Spectrum::splat(lib_c.f(wo, wi)));
            assert_eq!(mc.pdf(wo, wi), lib_c.pdf(wo, wi));
        }
    }
}

#[test]
fn smooth_conductor_reflects_with_the_fresnel_of_each_channel() {
    let gold = build(&MaterialDescription::Conductor {
        index: metal(Some("gold")),
    });
    let etas = gold_etas();
    for wo in [
        direction(0.0, 0.0),
        direction(45.0, 30.0),
        direction(85.0, 300.0),
    ] {
        let s = gold.sample(wo, 0.5, [0.5, 0.5]).unwrap();
        assert_eq!(s.wi, DVec3::new(-wo.x, -wo.y, wo.z));
        let w = s.weight();
        for c in 0..3 {
            let f = fresnel::conductor(wo.z, etas[c]).r;
            assert!(close(w[c], f, 1e-12), "{c}: {} vs {f}", w[c]);
        }
        // Gold: red reflects more than blue.
        assert!(w[0] > w[2], "{w:?}");
    }
    // eta and k given per channel: the same as the library's Fresnel of that index.
    let given = build(&MaterialDescription::Conductor {
        index: ConductorIndex {
            metal: None,
            eta: Some(ColorValue::Rgb([0.2, 1.1, 1.5])),
            k: Some(ColorValue::Grey(3.0)),
        },
    });
    let wo = direction(30.0, 0.0);
    let w = given.sample(wo, 0.5, [0.5, 0.5]).unwrap().weight();
    for (c, n) in [0.2, 1.1, 1.5].into_iter().enumerate() {
        let f = fresnel::conductor(wo.z, Complex64::new(n, 3.0)).r;
        assert!(close(w[c], f, 1e-12), "{c}");
    }
}

#[test]
fn smooth_dielectric_chooses_reflection_with_probability_fresnel() {
    let glass = build(&MaterialDescription::Dielectric {
        int_ior: GLASS,
        ext_ior: 1.0,
    });
    for wo in [
        direction(0.0, 0.0),
        direction(70.0, 30.0),
        below(30.0, 10.0),
        below(50.0, 10.0),
    ] {
        let eta_p = if wo.z > 0.0 { GLASS } else { 1.0 / GLASS };
        let terms = fresnel::dielectric(wo.z.abs(), eta_p);
        let r = terms.r;
        // Just below F: reflection; just above: refraction by Snell's law.
        let s = glass.sample(wo, r * (1.0 - 1e-9), [0.5, 0.5]).unwrap();
        assert_eq!(s.lobe, microscatter::bsdf::Lobe::SpecularReflection);
        assert_eq!(s.wi, DVec3::new(-wo.x, -wo.y, wo.z));
        assert!((s.weight()[0] - 1.0).abs() < 1e-12);
        if r < 1.0 {
            let t = glass.sample(wo, r + 1e-9 * (1.0 - r), [0.5, 0.5]).unwrap();
            assert_eq!(t.lobe, microscatter::bsdf::Lobe::SpecularTransmission);
            assert_eq!(t.eta, eta_p);
            assert!(t.wi.z * wo.z < 0.0);
            let sin_o = (1.0 - wo.z * wo.z).sqrt();
            let sin_t = (1.0 - t.wi.z * t.wi.z).sqrt();
            assert!(
                (sin_t * eta_p - sin_o).abs() < 1e-12,
                "Snell: {sin_t} {sin_o}"
            );
            // The tangential direction is reversed (wi and wo point away on both sides).
            assert!(t.wi.x * wo.x <= 0.0 && t.wi.y * wo.y <= 0.0);
            assert!((t.weight()[0] - 1.0 / (eta_p * eta_p)).abs() < 1e-12);
            assert_eq!(t.pdf, 1.0 - r);
        } else {
            assert!(terms.cos_theta_t.is_none(), "TIR expected at {wo:?}");
        }
        // The fraction of reflections is F (binomial, 5 standard errors).
        let n = 200_000;
        let mut rng = Pcg32::new(9, 9);
        let reflected = (0..n)
            .filter(|_| {
                let s = glass.sample(wo, rng.next_f64(), rng.next_2d()).unwrap();
                !s.lobe.is_transmission()
            })
            .count() as f64
            / n as f64;
        let se = (r * (1.0 - r) / n as f64).sqrt();
        assert!(
            (reflected - r).abs() <= 5.0 * se + 1e-12,
            "{reflected} vs {r}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Sides

#[test]
fn opaque_materials_are_black_from_behind() {
    use DistributionName::Ggx as G;
    let opaque = [
        build(&diffuse_desc(ALBEDO)),
        build(&MaterialDescription::Conductor {
            index: metal(Some("gold")),
        }),
        build(&rough_conductor_desc(0.3, G, Some("copper"), false)),
        build(&rough_conductor_desc(0.3, G, None, true)),
        merl_lambertian().clone(),
    ];
    let front = [direction(10.0, 0.0), direction(60.0, 120.0)];
    for m in &opaque {
        let name = m.type_name();
        for &wo in &front {
            for &wi in &front {
                for (a, b) in [(mirror(wo), wi), (wo, mirror(wi)), (mirror(wo), mirror(wi))] {
                    assert_eq!(m.eval(a, b), Spectrum::ZERO, "{name}");
                    assert_eq!(m.pdf(a, b), 0.0, "{name}");
                }
            }
            for u_lobe in [0.1, 0.9] {
                assert!(m.sample(mirror(wo), u_lobe, [0.3, 0.4]).is_none(), "{name}");
            }
        }
    }
    // ... and not black in front (the checks above can fail).
    let d = &opaque[0];
    assert_eq!(d.eval(front[0], front[1]), Spectrum(ALBEDO.map(|a| a / PI)));
}

#[test]
fn twosided_from_the_back_equals_the_front() {
    let inner = build(&diffuse_desc(ALBEDO));
    for inner_desc in [
        diffuse_desc(ALBEDO),
        rough_conductor_desc(0.3, DistributionName::Ggx, Some("gold"), true),
    ] {
        let one = build(&inner_desc);
        let two = build(&MaterialDescription::Twosided {
            material: Box::new(inner_desc),
        });
        for (wo, wi) in direction_pairs() {
            assert_eq!(two.eval(wo, wi), one.eval(wo, wi));
            assert_eq!(two.eval(mirror(wo), mirror(wi)), one.eval(wo, wi));
            assert_eq!(two.pdf(mirror(wo), mirror(wi)), one.pdf(wo, wi));
            // Light never crosses: wo behind, wi in front is black.
            assert_eq!(two.eval(mirror(wo), wi), Spectrum::ZERO);
            let (f, b) = (
                one.sample(wo, 0.4, [0.2, 0.7]).unwrap(),
                two.sample(mirror(wo), 0.4, [0.2, 0.7]).unwrap(),
            );
            assert_eq!(
                b,
                MaterialSample {
                    wi: mirror(f.wi),
                    ..f
                }
            );
        }
        assert!(!two.is_specular() && !two.has_transmission());
    }
    let two = build(&MaterialDescription::Twosided {
        material: Box::new(diffuse_desc(ALBEDO)),
    });
    let (front, back) = (
        albedo(&inner, direction(30.0, 0.0), 1000, 8),
        albedo(&two, below(30.0, 0.0), 1000, 8),
    );
    assert_eq!(front.radiance, back.radiance);
}

#[test]
fn null_passes_light_straight_through() {
    let m = build(&MaterialDescription::Null);
    assert!(m.is_null() && m.is_specular() && m.has_transmission());
    for wo in [direction(30.0, 10.0), below(70.0, 200.0)] {
        let s = m.sample(wo, 0.5, [0.5, 0.5]).unwrap();
        assert_eq!(s.wi, -wo);
        assert!(close_spectrum(s.weight(), Spectrum::ONE, 1e-15));
        assert_eq!(m.eval(wo, -wo), Spectrum::ZERO);
        assert_eq!(m.pdf(wo, -wo), 0.0);
    }
    for m in [
        build(&diffuse_desc(ALBEDO)),
        build(&MaterialDescription::Dielectric {
            int_ior: GLASS,
            ext_ior: 1.0,
        }),
    ] {
        assert!(!m.is_null());
    }
}

#[test]
fn specular_flags_and_names() {
    use DistributionName::Ggx as G;
    let expect = [
        (diffuse_desc(ALBEDO), "diffuse", false),
        (
            MaterialDescription::Dielectric {
                int_ior: GLASS,
                ext_ior: 1.0,
            },
            "dielectric",
            true,
        ),
        (
            MaterialDescription::Conductor { index: metal(None) },
            "conductor",
            true,
        ),
        (
            rough_conductor_desc(0.3, G, None, false),
            "rough_conductor",
            false,
        ),
        (
            rough_dielectric_desc(0.3, G, false),
            "rough_dielectric",
            false,
        ),
        (MaterialDescription::Null, "null", true),
        (
            MaterialDescription::Twosided {
                material: Box::new(MaterialDescription::Conductor { index: metal(None) }),
            },
            "twosided",
            true,
        ),
    ];
    for (desc, name, specular) in expect {
        let m = build(&desc);
        assert_eq!(m.type_name(), name);
        assert_eq!(m.is_specular(), specular, "{name}");
    }
    assert!(!merl_lambertian().is_specular());
    for name in ["gold", "silver", "copper", "aluminium"] {
        build(&MaterialDescription::Conductor {
            index: metal(Some(name)),
        });
    }
}

// ---------------------------------------------------------------------------------------
// Errors

#[test]
fn bad_values_are_named_with_their_field() {
    use DistributionName::{Beckmann as B, Ggx as G};
    let conductor = |metal: Option<&str>, eta: Option<ColorValue>, k: Option<ColorValue>| {
        MaterialDescription::Conductor {
            index: ConductorIndex {
                metal: metal.map(str::to_string),
                eta,
                k,
            },
        }
    };
    let dielectric = |int_ior, ext_ior| MaterialDescription::Dielectric { int_ior, ext_ior };
    let cases: Vec<(MaterialDescription, &str)> = vec![
        (
            diffuse_desc([1.2, 0.0, 0.0]),
            "reflectance: [1.2, 0, 0] must lie in [0, 1]",
        ),
        (
            MaterialDescription::Diffuse {
                reflectance: ColorValue::Grey(-0.5),
            },
            "reflectance: -0.5 must lie in [0, 1]",
        ),
        (
            rough_conductor_desc(-0.1, G, None, false),
            "alpha: -0.1 must be > 0",
        ),
        (
            rough_conductor_desc(f64::NAN, B, None, false),
            "alpha: NaN must be > 0",
        ),
        (rough_dielectric_desc(0.0, G, false), "alpha: 0 must be > 0"),
        (
            rough_conductor_desc(1.5, G, None, true),
            "alpha: 1.5 must be <= 1 with compensate",
        ),
        (
            conductor(Some("gold2"), None, None),
            "metal: \"gold2\" is not a built-in metal (gold, silver, copper, aluminium)",
        ),
        (
            conductor(Some("water"), None, None),
            "metal: \"water\" is not a built-in metal",
        ),
        (
            conductor(Some("gold"), Some(ColorValue::Grey(1.0)), None),
            "metal: give either a built-in metal or eta",
        ),
        (
            conductor(None, Some(ColorValue::Rgb([0.2, -1.0, 1.0])), None),
            "eta: [0.2, -1, 1] must be > 0",
        ),
        (
            conductor(
                None,
                Some(ColorValue::Grey(1.0)),
                Some(ColorValue::Grey(-2.0)),
            ),
            "k: -2 must be >= 0",
        ),
        (
            conductor(None, None, Some(ColorValue::Grey(3.0))),
            "k: 3 is given without eta",
        ),
        (dielectric(-1.0, 1.0), "int_ior: -1 must be > 0"),
        (dielectric(1.5, 0.0), "ext_ior: 0 must be > 0"),
        (dielectric(f64::INFINITY, 1.0), "int_ior: inf must be > 0"),
        (
            rough_dielectric_desc(0.3, B, true),
            "compensate: only GGX has dielectric energy tables",
        ),
        (
            MaterialDescription::RoughDielectric {
                alpha: 0.3,
                distribution: G,
                int_ior: 5.0,
                ext_ior: 1.0,
                compensate: true,
            },
            "compensate: eta is 5",
        ),
        (
            MaterialDescription::Twosided {
                material: Box::new(dielectric(1.5, 1.0)),
            },
            "material: twosided wraps opaque materials only, but \"dielectric\"",
        ),
        (
            MaterialDescription::Twosided {
                material: Box::new(MaterialDescription::Null),
            },
            "material: twosided wraps opaque materials only, but \"null\"",
        ),
        (
            MaterialDescription::Twosided {
                material: Box::new(rough_conductor_desc(-1.0, G, None, false)),
            },
            "alpha: -1 must be > 0",
        ),
    ];
    for (desc, expected) in cases {
        let e = build_err(&desc);
        assert!(e.message.starts_with(expected), "{desc:?}: {e}");
    }
    let e = Material::diffuse(Spectrum::rgb(0.5, -0.1, 0.2)).unwrap_err();
    assert!(
        e.message
            .starts_with("reflectance: [0.5, -0.1, 0.2] must lie in [0, 1]"),
        "{e}"
    );
    assert!(Material::diffuse(Spectrum::rgb(0.5, 1.0, 0.0)).is_ok());
}

#[test]
fn merl_file_errors_name_the_file() {
    let dir = scratch_dir("errors");
    let missing = MaterialDescription::Merl {
        path: PathBuf::from("missing.binary"),
    };
    let e = Material::from_description(&missing, &dir).unwrap_err();
    assert_eq!(
        e.file.as_deref(),
        Some(dir.join("missing.binary").as_path()),
        "{e}"
    );
    assert!(
        e.message.starts_with("path: cannot read the MERL table"),
        "{e}"
    );
    assert!(e.to_string().contains("missing.binary"), "{e}");

    std::fs::write(dir.join("short.binary"), [0u8; 100]).unwrap();
    let short = MaterialDescription::Merl {
        path: PathBuf::from("short.binary"),
    };
    let e = Material::from_description(&short, &dir).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(
        e.file.as_deref(),
        Some(dir.join("short.binary").as_path()),
        "{e}"
    );
    assert!(e.message.starts_with("path: not a MERL BRDF file"), "{e}");
}

#[test]
fn merl_eval_is_the_table() {
    // The Lambertian table in front: R / pi per channel, read through the relative path.
    let m = merl_lambertian();
    for (wo, wi) in [
        (direction(10.0, 0.0), direction(40.0, 100.0)),
        (direction(50.0, 0.0), direction(20.0, 300.0)),
    ] {
        let f = m.eval(wo, wi);
        for c in 0..3 {
            assert!(close(f[c], ALBEDO[c] / PI, 1e-12), "{f:?}");
        }
        // The sampler tabulates this table's lobe, the cosine, piecewise constant in
        // the half vector: its density is the cosine's to within the variation of
        // the density over one cell (rows of up to 2.8 degrees, columns of 5.6).
        let (pdf, cosine) = (m.pdf(wo, wi), wi.z / PI);
        assert!(close(pdf, cosine, 0.1), "pdf {pdf} against cos/pi {cosine}");
    }
}

/// MERL table of a GGX (alpha 0.08) gold conductor: a sharp lobe (generated once per
/// process).
fn merl_sharp_gold() -> &'static Material {
    static M: OnceLock<Material> = OnceLock::new();
    M.get_or_init(|| merl_ggx_gold("sharp_gold", 0.08))
}

/// Mean and variance per sample of the green-channel albedo estimate `f cos / pdf`
/// with `n` samples of the material's sampler, and with `n` cosine-distributed samples.
fn merl_estimates(m: &Material, wo: DVec3, n: usize, seed: u64) -> [(f64, f64); 2] {
    let moments = |w: &mut dyn FnMut() -> f64| {
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let v = w();
            s += v;
            s2 += v * v;
        }
        let mean = s / n as f64;
        (mean, (s2 / n as f64 - mean * mean).max(0.0))
    };
    let mut rng = Pcg32::new(seed, 5);
    let tabulated = moments(&mut || {
        let (u_lobe, u) = (rng.next_f64(), rng.next_2d());
        m.sample(wo, u_lobe, u).map_or(0.0, |s| s.weight()[1])
    });
    let mut rng = Pcg32::new(seed, 6);
    let cosine = moments(&mut || {
        let wi = microscatter::bsdf::lambertian::sample_cosine_hemisphere(rng.next_2d());
        if wi.z > 0.0 {
            m.eval(wo, wi)[1] * PI
        } else {
            0.0
        }
    });
    [tabulated, cosine]
}

#[test]
fn merl_sampling_follows_the_table_and_cuts_the_variance() {
    // Both estimators are unbiased for the same albedo, so their means agree within 5
    // combined standard errors; the tabulated one must have far less variance. The
    // ratios measured here (2026-12-25, these seeds): GGX 0.3 gold 70-330x, GGX 0.08
    // gold 240-2450x (growing towards grazing incidence). The thresholds sit a factor
    // of 3 below the smallest, because the cosine estimator's variance is itself
    // noisy: its weights are heavy-tailed, rare samples in the lobe dominate it.
    let n = 200_000;
    for (name, m, min_ratio) in [
        ("ggx 0.3 gold", merl_gold(), 20.0),
        ("ggx 0.08 gold", merl_sharp_gold(), 80.0),
    ] {
        for (k, wo) in [
            direction(0.0, 0.0),
            direction(45.0, 30.0),
            direction(75.0, 200.0),
        ]
        .into_iter()
        .enumerate()
        {
            let [(mt, vt), (mc, vc)] = merl_estimates(m, wo, n, 40 + k as u64);
            let se = ((vt + vc) / n as f64).sqrt();
            println!("{name} wo {wo:.3?}: albedo {mt:.5} / {mc:.5}, variance {vt:.3e} / {vc:.3e}, ratio {:.1}", vc / vt);
            assert!(
                (mt - mc).abs() <= 5.0 * se,
                "{name} wo {wo:?}: means {mt} and {mc}, se {se}"
            );
            assert!(
                vc >= min_ratio * vt,
                "{name} wo {wo:?}: variance {vt} tabulated, {vc} cosine"
            );
        }
    }
}
