//! Rendering: analytic shading values, exact ray counts, reproducibility.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::RenderOptions;
use prism::scene::{RenderSettings, SamplerKind};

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
        tile_size: Some(tile),
        ..RenderOptions::new(RenderSettings {
            width,
            height,
            spp,
            seed,
            ..prepared.scene.render.clone()
        })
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

/// Every scene file under `dir`, subfolders included, sorted.
fn scene_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            found.extend(scene_files(&path));
        } else if path.extension().is_some_and(|e| e == "toml") {
            found.push(path);
        }
    }
    found.sort();
    found
}

/// Loads a scene of scenes/; the benchmark's 1M-triangle mesh (generated, not committed)
/// is written to a temporary folder when scenes/bench/generated/ lacks it.
fn load_any_scene(path: &std::path::Path, scratch: &std::path::Path) -> prism::scene::Scene {
    let text = std::fs::read_to_string(path).unwrap();
    if !text.contains("generated/bigmesh.obj") || path.with_file_name("generated").is_dir() {
        return prism::scene::load(path).unwrap();
    }
    prism::bench::bigmesh::ensure(&scratch.join("generated/bigmesh.obj"), &mut |_, _| {}).unwrap();
    prism::scene::parse_str(&text, &scratch.join("bigmesh.toml"), scratch).unwrap()
}

/// Specialisation only removes code a scene cannot reach, so the specialised and the full
/// shader render every scene of scenes/ (subfolders included) bit for bit: the same
/// sums, squared sums and ray counts (all but the weight maxima, which only shaders with
/// secondary rays track) (lavapipe compiles both the same way; a driver that
/// contracted float operations differently in the two shaders would fail this).
#[test]
fn specialised_shader_renders_every_scene_bit_identically() {
    let Some(gpu) = gpu() else { return };
    let paths = scene_files(&repo_path("scenes"));
    assert!(paths.len() >= 30, "scenes missing: {}", paths.len());
    let scratch = std::env::temp_dir().join(format!("prism-specialised-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    let bits = |acc: &prism::render::Accumulation| -> Vec<u32> {
        acc.sum
            .iter()
            .chain(&acc.sum_sq)
            .chain(&acc.sum_odd)
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    };
    let mut differing = Vec::new();
    for path in &paths {
        let start = std::time::Instant::now();
        let prepared = Prepared::new(load_any_scene(path, &scratch));
        let mut options = RenderOptions::from_scene(&prepared.scene);
        (
            options.settings.width,
            options.settings.height,
            options.settings.spp,
        ) = (24, 24, 2);
        options.time_limit = None;
        let special = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        options.full_shader = true;
        let full = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        let worst = special
            .mean()
            .iter()
            .flatten()
            .zip(full.mean().iter().flatten())
            .map(|(x, y)| (x - y).abs() as f64)
            .fold(0.0, f64::max);
        // The weight maxima are only tracked by shaders with secondary rays.
        let identical =
            bits(&special) == bits(&full) && special.rays.counts() == full.rays.counts();
        eprintln!(
            "{}: specialised vs full: bit-identical {identical}, largest difference {worst:.2e} ({:.1} s)",
            path.display(),
            start.elapsed().as_secs_f64()
        );
        if !identical {
            differing.push((path.clone(), worst));
        }
    }
    std::fs::remove_dir_all(scratch).ok();
    assert!(differing.is_empty(), "specialised != full: {differing:?}");
}

/// A session that rendered one camera, restarted for another and sampled again holds the
/// image a fresh render of the second camera gives, bit for bit, with its ray counts: the
/// restart clears every sum and counter and takes the new constants (the preview relies
/// on it each time the camera moves).
#[test]
fn a_restarted_session_equals_a_fresh_render() {
    let Some(gpu) = gpu() else {
        return;
    };
    // Poisson: the new seed brings a new table, which the restart must upload too.
    for sampler in [SamplerKind::Sobol, SamplerKind::Poisson] {
        let mut prepared = Prepared::new(load_scene("scenes/showcase.toml"));
        let mut options = RenderOptions::new(RenderSettings {
            width: 40,
            height: 30,
            spp: 4,
            sampler,
            ..prepared.scene.render.clone()
        });
        let mut session =
            prism::render::Session::new(gpu, &prepared.scene, &prepared.gpu, &options, false)
                .unwrap();
        session
            .add_samples([0, 0, 40, 30], 0, 3, &mut |_| {})
            .unwrap();
        // Move the camera, change the seed (as the next frame of an animation does) and
        // start over on the same session.
        prepared.scene.camera.position += glam::DVec3::new(0.7, 0.3, -0.5);
        options.settings.seed += 17;
        session
            .restart(&prepared.scene.camera, options.settings.seed)
            .unwrap();
        session
            .add_samples([0, 0, 40, 30], 0, 4, &mut |_| {})
            .unwrap();
        let restarted = session.read().unwrap();
        let fresh = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        assert_eq!(restarted.rays, fresh.rays, "{sampler:?}: ray counts");
        assert!(
            restarted.sum == fresh.sum && restarted.sum_sq == fresh.sum_sq,
            "{sampler:?}: the restarted session's film differs from a fresh render"
        );
    }
}
