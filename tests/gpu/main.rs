//! Tests that need a GPU adapter (lavapipe in CI). One binary, so every test shares one
//! device and its pipeline cache: big shaders compile slowly on lavapipe.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod convergence;
mod golden;
mod images;
mod instances;
mod preview;
mod ray;
mod reliability;
mod render;
mod sampling;
mod secondary;
mod shards;
mod stress;
mod textures;
mod trace;

use prism::render::{Gpu, GpuOptions};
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

/// One sample per pixel through the pixel centre: every pixel is exactly the radiance of
/// one known ray, so tests can compare pixels with formulas and with each other.
pub fn render_exact(scene: &prism::scene::Scene, size: u32) -> Option<prism::render::Accumulation> {
    let gpu = gpu()?;
    let prepared = prism::Prepared::new(scene.clone());
    let options = prism::render::RenderOptions {
        width: size,
        height: size,
        spp: 1,
        sampler: prism::scene::SamplerKind::Center,
        ..prism::render::RenderOptions::from_scene(&prepared.scene)
    };
    Some(
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .expect("render"),
    )
}
