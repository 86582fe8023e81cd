//! Golden image tests: small renders compared with blessed PNGs under tests/golden.
//!
//! Each golden image records, in `<name>.driver`, the adapter and driver that blessed it,
//! and on further lines drivers since found to render it bit-identically (Mesa 22.3.6 and
//! 25.0.7's lavapipe both do). On those the render must equal the PNG exactly (8-bit sRGB
//! values): lavapipe's reruns are bit-identical, so any difference is a change of behaviour. On another driver,
//! whose rounding differs a little everywhere, the mean FLIP must stay below
//! [`OTHER_DRIVER_FLIP`], which moving one sphere by 0.1 units exceeds
//! (`slightly_changed_scene_fails`). `BLESS=1 cargo test --release golden` rewrites the
//! references and their driver lines (refused under `CI=true`); look at each image before
//! committing it. A failure writes actual, expected and difference images to tests/output.

use crate::common::image_compare::{
    Producer, Tolerance, assert_images_match, blessing, blessing_in,
};
use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::RenderOptions;

const SIZE: u32 = 96;
const SPP: u32 = 32;
/// Mean FLIP allowed against a golden image blessed on another driver. Measured: 0 on the
/// blessing driver; the moved sphere of `slightly_changed_scene_fails` gives 0.0090.
const OTHER_DRIVER_FLIP: f64 = 0.004;

/// The render quantised to 8-bit sRGB as a PNG stores it, back in linear values.
fn render_quantised(scene: prism::scene::Scene) -> Option<Vec<[f32; 3]>> {
    let gpu = gpu()?;
    let prepared = Prepared::new(scene);
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.width = SIZE;
    options.settings.height = SIZE;
    options.settings.spp = SPP;
    let acc = prepared
        .render(gpu, &options, &mut |_, _| {})
        .expect("render");
    Some(quantise(&acc.mean()))
}

fn quantise(linear: &[[f32; 3]]) -> Vec<[f32; 3]> {
    prism::output::to_srgb8(linear)
        .chunks(3)
        .map(|p| [0, 1, 2].map(|c| prism::output::srgb_to_linear(p[c] as f32 / 255.0)))
        .collect()
}

fn golden_path(name: &str, ext: &str) -> std::path::PathBuf {
    repo_path(&format!("tests/golden/{name}.{ext}"))
}

fn read_golden(name: &str) -> Vec<[f32; 3]> {
    let (w, h, pixels) = prism::output::read_image(&golden_path(name, "png"))
        .unwrap_or_else(|e| panic!("golden {name}: {e} (run with BLESS=1 to create it)"));
    assert_eq!((w, h), (SIZE, SIZE), "golden {name} has the wrong size");
    pixels
}

/// The drivers `name` is exact on: the one that blessed it (first line, as
/// [`Producer::describe`] wrote it) and any since checked to render it bit-identically.
fn exact_drivers(name: &str) -> Vec<String> {
    std::fs::read_to_string(golden_path(name, "driver"))
        .unwrap_or_else(|e| panic!("golden {name}: no driver record: {e}"))
        .lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

fn tolerance_for(name: &str, producer: &Producer) -> Tolerance {
    if exact_drivers(name).contains(&producer.describe()) {
        Tolerance::Exact
    } else {
        Tolerance::Flip(OTHER_DRIVER_FLIP)
    }
}

fn check_golden(name: &str, scene_file: &str) {
    let Some(actual) = render_quantised(load_scene(scene_file)) else {
        return;
    };
    let producer = Producer::of(gpu().unwrap());
    if blessing() {
        prism::output::write_image(&golden_path(name, "png"), SIZE, SIZE, &actual).unwrap();
        std::fs::write(golden_path(name, "driver"), producer.describe() + "\n").unwrap();
        return;
    }
    let expected = read_golden(name);
    let tolerance = tolerance_for(name, &producer);
    let d = assert_images_match(name, &producer, SIZE, SIZE, &actual, &expected, tolerance);
    eprintln!("golden {name}: {tolerance:?}, {d:?}");
}

#[test]
fn golden_showcase() {
    check_golden("showcase", "scenes/showcase.toml");
}

#[test]
fn golden_hard_shadows() {
    check_golden("hard_shadows", "scenes/hard_shadows.toml");
}

/// The comparison must be able to fail under either tolerance: moving one sphere by 0.1
/// units (a few pixels at 96 px) breaks the exact match and exceeds the other-driver FLIP
/// bound.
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
    let Some(actual) = render_quantised(scene) else {
        return;
    };
    let producer = Producer::of(gpu().unwrap());
    let expected = read_golden("showcase");
    for tolerance in [Tolerance::Exact, Tolerance::Flip(OTHER_DRIVER_FLIP)] {
        let caught = std::panic::catch_unwind(|| {
            assert_images_match(
                "moved-sphere",
                &producer,
                SIZE,
                SIZE,
                &actual,
                &expected,
                tolerance,
            )
        });
        assert!(caught.is_err(), "a moved sphere passed {tolerance:?}");
    }
}

#[test]
fn bless_is_refused_under_ci() {
    assert!(blessing_in(Some("1"), None));
    assert!(!blessing_in(None, Some("true")));
    let refused = std::panic::catch_unwind(|| blessing_in(Some("1"), Some("true")));
    assert!(refused.is_err(), "BLESS=1 under CI=true was accepted");
}
