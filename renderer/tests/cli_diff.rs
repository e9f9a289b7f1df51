//! `microscatter diff` on images whose difference is known: pure noise (z-scores of
//! unit variance) and a bias (z-scores that grow with it).

use std::path::{Path, PathBuf};
use std::process::Command;

use microscatter::sampling::Pcg32;
use microscatter_render::film::{Film, RenderInfo};
use serde_json::Value;

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "microscatter-cli-diff-{}-{name}",
        std::process::id()
    ))
}

/// A 64 x 64 render of a constant 0.5 (plus `bias` in red) with Gaussian-ish noise of
/// standard deviation 0.1 per sample, 16 samples per pixel, stderr layer included.
fn noisy(path: &Path, seed: u64, bias: f64) {
    let mut rng = Pcg32::new(seed, 3);
    let mut film = Film::full(64, 64);
    for y in 0..64 {
        for x in 0..64 {
            for _ in 0..16 {
                // Sum of 12 uniforms - 6: unit variance.
                let mut g = || (0..12).map(|_| rng.next_f64()).sum::<f64>() - 6.0;
                let (r, gr, b) = (g(), g(), g());
                film.add_sample(x, y, [0.5 + bias + 0.1 * r, 0.5 + 0.1 * gr, 0.5 + 0.1 * b]);
            }
        }
    }
    film.write_exr(path, &RenderInfo::default(), true).unwrap();
}

fn diff(a: &Path, b: &Path) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .args([
            "diff",
            &a.display().to_string(),
            &b.display().to_string(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn noise_gives_unit_z_scores_and_a_bias_does_not() {
    let (a, b, c) = (temp("a.exr"), temp("b.exr"), temp("c.exr"));
    noisy(&a, 1, 0.0);
    noisy(&b, 2, 0.0);
    // A bias of 0.01 is 0.01 / (0.1 sqrt(2/16) / 8) = 2.3 standard errors of a block mean.
    noisy(&c, 3, 0.01);
    let same = diff(&a, &b);
    assert!(same["noise_from"]
        .as_str()
        .unwrap()
        .contains("stderr layer"));
    for ch in same["channels"].as_array().unwrap() {
        let z = ch["z_rms"].as_f64().unwrap();
        // 64 blocks: the RMS of 64 unit normals is 1 +- 0.09.
        assert!((0.7..1.3).contains(&z), "{ch}");
        assert!((ch["mean_a"].as_f64().unwrap() - 0.5).abs() < 0.002, "{ch}");
        // RMSE of two independent means of 16 samples of sd 0.1: 0.1 sqrt(2/16).
        assert!((ch["rmse"].as_f64().unwrap() / (0.1 * (2.0f64 / 16.0).sqrt()) - 1.0).abs() < 0.05);
    }
    let biased = diff(&c, &b);
    let red = &biased["channels"][0];
    assert!(red["z_rms"].as_f64().unwrap() > 2.0, "{red}");
    assert!(biased["channels"][1]["z_rms"].as_f64().unwrap() < 1.3);
    for p in [a, b, c] {
        std::fs::remove_file(p).unwrap();
    }
}

#[test]
fn images_of_different_sizes_are_refused() {
    let (a, b) = (temp("small.exr"), temp("large.exr"));
    Film::full(4, 4)
        .write_exr(&a, &RenderInfo::default(), false)
        .unwrap();
    Film::full(8, 4)
        .write_exr(&b, &RenderInfo::default(), false)
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .args(["diff", &a.display().to_string(), &b.display().to_string()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("4 x 4 pixels but") && err.contains("8 x 4"),
        "{err}"
    );
    let missing = Command::new(env!("CARGO_BIN_EXE_microscatter"))
        .args(["diff", "/nonexistent/a.exr", &b.display().to_string()])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/a.exr"));
    for p in [a, b] {
        std::fs::remove_file(p).unwrap();
    }
}

/// `--png` draws the block differences: a brighter half of the image turns red, the
/// noise-only half stays (nearly) white, and an existing PNG that microscatter did not
/// write is not replaced.
#[test]
fn the_difference_picture_is_red_where_a_is_brighter() {
    let (a, b) = (temp("png-a.exr"), temp("png-b.exr"));
    let mut film_a = Film::full(32, 16);
    let mut film_b = Film::full(32, 16);
    for y in 0..16 {
        for x in 0..32 {
            // A is 20 % brighter on the left half; both noise-free.
            let va = if x < 16 { 0.6 } else { 0.5 };
            film_a.add_sample(x, y, [va; 3]);
            film_b.add_sample(x, y, [0.5; 3]);
        }
    }
    film_a.write_exr(&a, &RenderInfo::default(), false).unwrap();
    film_b.write_exr(&b, &RenderInfo::default(), false).unwrap();
    let png = temp("diff.png");
    let _ = std::fs::remove_file(&png);
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_microscatter"))
            .args(["diff", &a.display().to_string(), &b.display().to_string()])
            .args(["--png", &png.display().to_string()])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--block", "4"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (32, 16));
    let pixel = |x: usize, y: usize| {
        let k = 3 * (y * 32 + x);
        [buf[k], buf[k + 1], buf[k + 2]]
    };
    // +20 % at a range of 10 %: saturated red; no difference: white.
    assert_eq!(pixel(2, 2), [255, 0, 0]);
    assert_eq!(pixel(30, 10), [255, 255, 255]);
    // A PNG not written by microscatter is not replaced.
    std::fs::write(&png, b"not ours").unwrap();
    let out = run(&[]);
    assert!(!out.status.success());
    assert_eq!(std::fs::read(&png).unwrap(), b"not ours");
    for p in [a, b, png] {
        let _ = std::fs::remove_file(p);
    }
}
