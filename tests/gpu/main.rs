//! Tests that need a GPU adapter (lavapipe in CI). One binary, so every test shares one
//! device and its pipeline cache: big shaders compile slowly on lavapipe.

#[path = "../common/mod.rs"]
mod common;

mod aovs;
mod bsdf;
mod cli;
mod convergence;
mod dispatch;
mod emitters;
mod environment;
mod golden;
mod gpu_check;
mod images;
mod instances;
mod meaning;
mod path;
// The window exists only in builds with the `preview` feature (the default).
#[cfg(feature = "preview")]
mod preview;
mod ray;
mod records;
mod reliability;
mod render;
mod sampling;
mod secondary;
mod sequence;
mod shading;
mod shards;
mod stopping;
mod stress;
mod textures;
mod trace;

use prism::render::{Gpu, GpuOptions};
use prism::scene::{FilterKind, RenderSettings, SamplerKind};
use std::sync::OnceLock;

/// The shared device. Without an adapter a local run skips with a reason; under CI
/// (CI=true) a missing adapter fails, so GPU tests can never silently stop running.
pub fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| match Gpu::new(&GpuOptions::default()) {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true" || v == "1") {
                panic!("CI requires a GPU adapter (lavapipe): {e}");
            }
            eprintln!("skipping GPU tests: {e}");
            None
        }
    })
    .as_ref()
}

/// Render settings for probe kernels of the sampling code: `sampler` with `filter` at
/// `spp` on a `size`×`size` image, no secondary rays.
pub fn probe_settings(
    size: u32,
    seed: u32,
    spp: u32,
    sampler: SamplerKind,
    filter: FilterKind,
) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        seed,
        spp,
        sampler,
        filter,
        adaptive_min_spp: 8,
        adaptive_threshold: 0.01,
        ..single_pixel()
    }
}

/// One pixel, one centred sample, no secondary rays: for probe kernels that need only the
/// scene's constants.
pub fn single_pixel() -> RenderSettings {
    RenderSettings {
        width: 1,
        height: 1,
        seed: 0,
        spp: 1,
        sampler: SamplerKind::Center,
        filter: FilterKind::Box,
        adaptive_min_spp: 2,
        adaptive_threshold: 1.0,
        max_depth: 0,
        min_weight: 0.0,
        ray_stack_limit: Some(1),
        background: glam::Vec3::ZERO,
        light_selection: prism::scene::LightSelection::All,
        bvh: prism::scene::BvhKind::Binary,
        integrator: prism::scene::IntegratorKind::Whitted,
        path_sampling: prism::scene::PathSampling::Mis,
    }
}

/// Pixel `i`'s mean in channel `c` and the standard error of that mean, from its sums.
pub fn mean_and_error(acc: &prism::render::Accumulation, i: usize, c: usize) -> (f64, f64) {
    let n = acc.sum[i][3] as f64;
    let m = acc.sum[i][c] as f64 / n;
    let var = (acc.sum_sq[i][c] as f64 / n - m * m).max(0.0);
    (m, (var / n).sqrt())
}

/// How many of the pixel channels of two renders of one image differ by more than three
/// standard errors of the difference, and how many there are (a per-pixel Z-test).
pub fn pixel_channels_past_z3(
    a: &prism::render::Accumulation,
    b: &prism::render::Accumulation,
) -> (usize, usize) {
    let mut past = 0;
    for i in 0..a.sum.len() {
        for c in 0..3 {
            let (m1, e1) = mean_and_error(a, i, c);
            let (m2, e2) = mean_and_error(b, i, c);
            if (m1 - m2).abs() > 3.0 * e1.hypot(e2).max(1e-6) {
                past += 1;
            }
        }
    }
    (past, 3 * a.sum.len())
}

/// The world-space ray (origin, unit direction) through the centre of pixel (x, y) of a
/// square `size`×`size` render of `scene`'s pinhole camera, in f64: the ray `render_exact`
/// samples there, for tests to follow on the CPU.
pub fn pixel_centre_ray(
    scene: &prism::scene::Scene,
    size: u32,
    x: u32,
    y: u32,
) -> (glam::DVec3, glam::DVec3) {
    let (right, up, forward) = scene.camera.basis();
    let tan = (scene.camera.fov_y_deg.to_radians() / 2.0).tan();
    let sx = (2.0 * (x as f64 + 0.5) / size as f64 - 1.0) * tan;
    let sy = (1.0 - 2.0 * (y as f64 + 0.5) / size as f64) * tan;
    let eye = scene.camera.position + scene.render_origin;
    (eye, (forward + sx * right + sy * up).normalize())
}

/// One sample per pixel through the pixel centre: every pixel is exactly the radiance of
/// one known ray, so tests can compare pixels with formulas and with each other.
pub fn render_exact(scene: &prism::scene::Scene, size: u32) -> Option<prism::render::Accumulation> {
    let gpu = gpu()?;
    let prepared = prism::Prepared::new(scene.clone());
    let options = prism::render::RenderOptions::new(RenderSettings {
        width: size,
        height: size,
        spp: 1,
        sampler: prism::scene::SamplerKind::Center,
        ..prepared.scene.render.clone()
    });
    Some(
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .expect("render"),
    )
}
