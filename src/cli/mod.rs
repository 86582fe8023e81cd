//! One module per command: each parses nothing itself (clap does, from the `Args` structs
//! here) and only reports; the work is in the library.

pub mod bench;
pub mod converge;
pub mod diff;
pub mod info;
pub mod merge;
#[cfg(feature = "preview")]
pub mod preview;
pub mod progress;
pub mod render;
pub mod shader;

use anyhow::Context;
use prism::Error;
use prism::render::{Gpu, GpuOptions};
use prism::report;
use std::path::Path;

/// Opens the device, warning once on stderr when it is an outdated software driver.
pub fn open_gpu(options: &GpuOptions) -> prism::Result<Gpu> {
    let gpu = Gpu::new(options)?;
    if let Some(warning) = prism::render::device::outdated_driver_warning(&gpu.info) {
        report!("warning: {warning}");
    }
    Ok(gpu)
}

/// Loads a scene and shows its warnings (no lights, a missing MTL file) on stderr.
pub fn load_scene(path: &Path) -> prism::Result<prism::scene::Scene> {
    let scene = prism::scene::load(path)?;
    for warning in &scene.warnings {
        report!("warning: {}: {warning}", path.display());
    }
    Ok(scene)
}

/// `prism preview` in a build without the window: the command stays, so a script or the
/// README's instructions meet this explanation rather than clap's "unrecognized
/// subcommand", which reads like a typo or an old version.
#[cfg(not(feature = "preview"))]
pub fn preview_not_built() -> anyhow::Result<()> {
    Err(Error::Usage(
        "this prism was built without the preview window (cargo build --no-default-features): \
         build it with the default features for `prism preview`, or render headless with \
         `prism render`"
            .into(),
    )
    .into())
}

/// Pretty JSON, written atomically like every output.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value).context("encoding JSON")?;
    prism::output::write_atomically(path, |tmp| {
        std::fs::write(tmp, &text).map_err(|e| Error::Io {
            path: tmp.to_path_buf(),
            source: e,
        })
    })?;
    Ok(())
}
