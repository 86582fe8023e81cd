//! Golden image tests: small renders compared with blessed PNGs under tests/golden.
//!
//! Metric: RMSE of the 8-bit sRGB values (scaled to [0, 1]) against the golden image,
//! threshold 0.01 (about 2.5 levels of 255). The same seed gives the same image on one
//! driver; the threshold leaves room for another driver's rounding while a scene change of
//! a few pixels (see `slightly_changed_scene_fails`) stays far above it.
//! `BLESS=1 cargo test --release golden` rewrites the references; look at each one before
//! committing it. A failing test writes `tests/output/<name>-actual.png`.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::RenderOptions;

const SIZE: u32 = 96;
const SPP: u32 = 32;
const THRESHOLD: f64 = 0.01;

fn render_srgb(scene: prism::scene::Scene) -> Option<Vec<u8>> {
    let gpu = gpu()?;
    let prepared = Prepared::new(scene);
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.width = SIZE;
    options.height = SIZE;
    options.spp = SPP;
    let acc = prepared
        .render(gpu, &options, &mut |_, _| {})
        .expect("render");
    Some(prism::output::to_srgb8(&acc.mean()))
}

fn srgb_rmse(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| ((x as f64 - y as f64) / 255.0).powi(2))
        .sum();
    (sum / a.len() as f64).sqrt()
}

fn golden_path(name: &str) -> std::path::PathBuf {
    repo_path(&format!("tests/golden/{name}.png"))
}

fn read_golden(name: &str) -> Vec<u8> {
    let img = image::open(golden_path(name))
        .unwrap_or_else(|e| panic!("golden {name}: {e} (run with BLESS=1 to create it)"));
    img.to_rgb8().into_raw()
}

fn check_golden(name: &str, scene_file: &str) {
    let Some(actual) = render_srgb(load_scene(scene_file)) else {
        return;
    };
    if std::env::var("BLESS").is_ok_and(|v| v == "1") {
        image::RgbImage::from_raw(SIZE, SIZE, actual)
            .unwrap()
            .save(golden_path(name))
            .unwrap();
        return;
    }
    let golden = read_golden(name);
    let e = srgb_rmse(&actual, &golden);
    eprintln!("golden {name}: sRGB RMSE {e:.5} (threshold {THRESHOLD})");
    if e > THRESHOLD {
        let out = repo_path("tests/output");
        std::fs::create_dir_all(&out).unwrap();
        let path = out.join(format!("{name}-actual.png"));
        image::RgbImage::from_raw(SIZE, SIZE, actual)
            .unwrap()
            .save(&path)
            .unwrap();
        panic!(
            "{name}: RMSE {e:.5} > {THRESHOLD}; actual image in {}",
            path.display()
        );
    }
}

#[test]
fn golden_showcase() {
    check_golden("showcase", "scenes/showcase.toml");
}

#[test]
fn golden_hard_shadows() {
    check_golden("hard_shadows", "scenes/hard_shadows.toml");
}

/// The diff must be able to fail: moving one sphere by 0.1 units (a few pixels at 96 px) is
/// caught by the same metric and threshold.
#[test]
fn slightly_changed_scene_fails() {
    let path = repo_path("scenes/showcase.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let moved = text.replace("center = [-2.3, 1.0, 0.3]", "center = [-2.2, 1.0, 0.3]");
    assert_ne!(
        text, moved,
        "the showcase no longer has the sphere this test moves"
    );
    let scene = prism::scene::parse_str(&moved, &path, path.parent().unwrap()).unwrap();
    let Some(actual) = render_srgb(scene) else {
        return;
    };
    let e = srgb_rmse(&actual, &read_golden("showcase"));
    eprintln!("moved sphere: sRGB RMSE {e:.5}");
    assert!(e > THRESHOLD, "a moved sphere passed the diff (RMSE {e})");
}
