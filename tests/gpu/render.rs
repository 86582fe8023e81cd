//! Rendering: analytic shading values, exact ray counts, reproducibility.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::RenderOptions;

fn render(
    scene: &str,
    width: u32,
    height: u32,
    spp: u32,
    seed: u32,
    tile: u32,
) -> Option<prism::render::Accumulation> {
    let gpu = gpu()?;
    let dir = repo_path("scenes");
    let scene = prism::scene::parse_str(scene, &dir.join("test.toml"), &dir).unwrap();
    let prepared = Prepared::new(scene);
    let options = RenderOptions {
        width,
        height,
        spp,
        seed,
        tile_size: tile,
        ..RenderOptions::from_scene(&prepared.scene)
    };
    Some(
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .expect("render"),
    )
}

/// Camera straight above a plane with a point light at the camera: the Lambert term at the
/// point seen through a pixel is kd · cos θ = kd · h / distance (no attenuation).
const LAMBERT_PLANE: &str = r#"
    [camera]
    position = [0, 4, 0]
    look_at = [0, 0, 0]
    up = [0, 0, -1]
    fov_deg = 60
    [materials.grey]
    diffuse = [0.5, 0.25, 0.125]
    [[objects]]
    type = "plane"
    material = "grey"
    [[lights]]
    type = "point"
    position = [0, 4, 0]
    intensity = 2
"#;

#[test]
fn lambert_plane_matches_analytic_radiance() {
    let n = 33;
    let Some(acc) = render(LAMBERT_PLANE, n, n, 16, 0, 256) else {
        return;
    };
    let mean = acc.mean();
    let tan_half = (30f64).to_radians().tan();
    let mut worst: f64 = 0.0;
    for (x, y) in [(16, 16), (0, 0), (32, 0), (5, 27), (16, 3)] {
        // Direction of the pixel centre; the pixel's average differs only to second order.
        let sx = (2.0 * (x as f64 + 0.5) / n as f64 - 1.0) * tan_half;
        let sy = (1.0 - 2.0 * (y as f64 + 0.5) / n as f64) * tan_half;
        let cos = 1.0 / (1.0 + sx * sx + sy * sy).sqrt();
        let expected = [0.5, 0.25, 0.125].map(|kd| 2.0 * kd * cos);
        let got = mean[y * n as usize + x];
        for c in 0..3 {
            worst = worst.max((got[c] as f64 - expected[c]).abs() / expected[c]);
        }
    }
    assert!(worst < 2e-3, "relative error {worst}");
}

#[test]
fn ray_counts_are_exact_and_no_nan() {
    // Every camera ray hits the plane and every hit is lit from the front: one shadow ray each.
    let Some(acc) = render(LAMBERT_PLANE, 20, 12, 3, 0, 8) else {
        return;
    };
    assert_eq!(acc.rays.camera, 20 * 12 * 3);
    assert_eq!(acc.rays.shadow, 20 * 12 * 3);
    assert_eq!(acc.rays.nan_samples, 0);
    assert!(acc.sum.iter().all(|s| s[3] == 3.0));
}

#[test]
fn same_seed_is_bit_identical_whatever_the_tiling() {
    let scene = std::fs::read_to_string(repo_path("scenes/showcase.toml")).unwrap();
    let Some(a) = render(&scene, 40, 30, 8, 5, 256) else {
        return;
    };
    let b = render(&scene, 40, 30, 8, 5, 256).unwrap();
    let tiled = render(&scene, 40, 30, 8, 5, 7).unwrap();
    let other_seed = render(&scene, 40, 30, 8, 6, 256).unwrap();
    let bits = |acc: &prism::render::Accumulation| -> Vec<u32> {
        acc.sum
            .iter()
            .chain(&acc.sum_sq)
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b), "two runs differ");
    assert_eq!(bits(&a), bits(&tiled), "tiling changed the image");
    assert_ne!(bits(&a), bits(&other_seed), "the seed has no effect");
}

/// Specialisation only removes code a scene cannot reach, so the specialised and the full
/// shader give the same image for every scene in scenes/. Expected bit-identical; allowed
/// a relative difference of 1e-5 per pixel in case the driver's optimiser contracts float
/// operations differently in the two shaders (it has not so far; the test prints it).
#[test]
fn specialised_and_full_shader_render_the_same_image() {
    let Some(gpu) = gpu() else { return };
    let mut scenes: Vec<_> = std::fs::read_dir(repo_path("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(!scenes.is_empty());
    for path in scenes {
        let prepared = Prepared::new(prism::scene::load(&path).unwrap());
        let mut options = RenderOptions::from_scene(&prepared.scene);
        options.width = 32;
        options.height = 32;
        options.spp = 4;
        let special = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        options.full_shader = true;
        let full = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        let (a, b) = (special.mean(), full.mean());
        let identical = a
            .iter()
            .flatten()
            .zip(b.iter().flatten())
            .all(|(x, y)| x.to_bits() == y.to_bits());
        let worst = a
            .iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| ((x - y).abs() / x.abs().max(1e-3)) as f64)
            .fold(0.0, f64::max);
        eprintln!(
            "{}: specialised vs full: bit-identical {identical}, worst relative difference {worst:.2e}",
            path.display()
        );
        assert!(worst <= 1e-5, "{}: {worst}", path.display());
        // The weight maxima are only tracked by shaders with secondary rays.
        let traced = |r: prism::render::RayCounts| {
            (
                r.camera,
                r.shadow,
                r.secondary,
                r.nan_samples,
                r.pruned_branches,
                r.dropped_branches,
            )
        };
        assert_eq!(
            traced(special.rays),
            traced(full.rays),
            "{}: different rays traced",
            path.display()
        );
    }
}
