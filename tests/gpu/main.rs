//! Tests that need a GPU adapter (lavapipe in CI). One binary, so every test shares one
//! device and its pipeline cache: big shaders compile slowly on lavapipe.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod convergence;
mod golden;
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
