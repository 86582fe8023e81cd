//! `prism preview`: the interactive window.

use super::open_gpu;
use prism::Error;
use prism::render::GpuOptions;
use prism::scene::check_image_side;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PreviewArgs {
    /// The scene file (reloaded when it changes).
    scene: PathBuf,
    /// Window width in pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Window height in pixels.
    #[arg(long, default_value_t = 360)]
    height: u32,
    /// Exit after this many frames, writing the screenshot.
    #[arg(long)]
    frames: Option<u32>,
    /// Screenshot file (P key, and the end of a --frames run); the camera goes beside
    /// it as NAME.camera.toml.
    #[arg(long, default_value = "preview.png")]
    screenshot: PathBuf,
    /// GPU time budget per frame, milliseconds.
    #[arg(long, default_value_t = 33.0)]
    frame_ms: f64,
    /// Orbit the camera every frame (a scripted flight, to measure the frame rate).
    #[arg(long)]
    auto_orbit: bool,
}

pub fn run(args: PreviewArgs, gpu_options: &GpuOptions) -> anyhow::Result<()> {
    let PreviewArgs {
        scene,
        width,
        height,
        frames,
        screenshot,
        frame_ms,
        auto_orbit,
    } = args;
    for (name, side) in [("--width", width), ("--height", height)] {
        check_image_side(name, side, prism::preview::MAX_WINDOW_SIDE).map_err(Error::Usage)?;
    }
    if let Some(missing) = missing_display() {
        return Err(Error::Usage(missing).into());
    }
    prism::output::check_outputs(&[("--screenshot", screenshot.as_path())])?;
    prism::preview::run(
        &open_gpu(gpu_options)?,
        prism::preview::PreviewOptions {
            scene_path: scene,
            width,
            height,
            frames,
            auto_orbit,
            screenshot,
            target_frame_seconds: frame_ms / 1e3,
        },
    )
}

/// On Linux and the BSDs a window needs an X11 or Wayland display; without one, say so
/// and what to do instead of passing on the windowing library's error.
fn missing_display() -> Option<String> {
    if !cfg!(all(unix, not(target_os = "macos"))) {
        return None;
    }
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") || set("WAYLAND_DISPLAY") || set("WAYLAND_SOCKET") {
        return None;
    }
    Some(
        "prism preview needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: \
         render headless with `prism render`, or give the preview a virtual display \
         (`xvfb-run -a prism preview ...`)"
            .into(),
    )
}
