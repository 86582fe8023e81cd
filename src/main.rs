//! The `prism` command line: argument parsing and reporting only; the work is in the library.

mod cli;

use clap::{Parser, Subcommand};
use cli::diff::DiffFailed;
use cli::render::Interrupted;
use prism::Error;
use prism::render::GpuOptions;
use prism::report;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "prism",
    version,
    about = "A GPU compute-shader ray tracer (WGSL on Vulkan through wgpu)"
)]
struct Cli {
    /// Graphics backend: vulkan (default), gl, metal, dx12 or all.
    #[arg(long, global = true, env = "PRISM_BACKEND", help_heading = "Device")]
    backend: Option<String>,
    /// Use the adapter whose name contains this text (see `prism info`).
    #[arg(long, global = true, env = "PRISM_ADAPTER", help_heading = "Device")]
    adapter: Option<String>,
    /// Folder for compiled pipelines (default: the user cache folder, e.g. ~/.cache/prism).
    #[arg(long, global = true, env = "PRISM_CACHE_DIR", help_heading = "Device")]
    cache_dir: Option<PathBuf>,
    /// Keep no compiled pipelines on disk.
    #[arg(long, global = true, help_heading = "Device")]
    no_pipeline_cache: bool,
    #[command(subcommand)]
    command: Command,
}

// Parsed once per run: the size of the render variant costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Render a scene file to an image (.png: 8-bit sRGB, .exr: linear float).
    // A negative value reaches the option (and its check), not the scene argument.
    #[command(allow_negative_numbers = true)]
    Render(cli::render::RenderArgs),
    /// Print the assembled WGSL a scene gets.
    Shader(cli::shader::ShaderArgs),
    /// List the GPU adapters, their limits and features.
    Info,
    /// Error against time: render at 1, 2, 4, ... spp per sampler against a reference and
    /// write DIR/convergence.csv and DIR/convergence.png.
    #[command(allow_negative_numbers = true)]
    Converge(cli::converge::ConvergeArgs),
    /// Combine partial renders (`--partial`) into one image.
    Merge(cli::merge::MergeArgs),
    /// Compare two images (PNG or EXR); exit status 1 when the difference passes the threshold.
    #[command(allow_negative_numbers = true)]
    Diff(cli::diff::DiffArgs),
    /// A window that refines the render while you move the camera (X11; see README).
    #[cfg(feature = "preview")]
    #[command(allow_negative_numbers = true)]
    Preview(cli::preview::PreviewArgs),
    /// Not in this build (built with --no-default-features): the interactive window.
    #[cfg(not(feature = "preview"))]
    #[command(disable_help_flag = true)]
    Preview {
        /// Whatever was given; the command only explains that it is missing.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
        ignored: Vec<std::ffi::OsString>,
    },
    /// Benchmarks (figures live here, never in timed tests): `suite` (the default), `trace`
    /// and `specialisation`.
    Bench {
        #[command(subcommand)]
        what: Option<cli::bench::BenchCommand>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Preview { .. }) {
        keep_the_display_stack_quiet();
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(Interrupted(signal)) = e.downcast_ref::<Interrupted>() {
                return ExitCode::from((128 + signal) as u8);
            }
            if let Some(failed) = e.downcast_ref::<DiffFailed>() {
                report!("{failed}");
                return ExitCode::from(1);
            }
            match e.downcast_ref::<Error>() {
                // Library errors carry their whole story (path, position, cause) already.
                Some(lib) => {
                    report!("error: {lib}");
                    ExitCode::from(lib.exit_code() as u8)
                }
                None => {
                    report!("error: {e:#}");
                    ExitCode::from(1)
                }
            }
        }
    }
}

/// A headless command must not talk to the display stack, but some drivers do while the
/// Vulkan instance is created (Mesa 22's lavapipe connects to Wayland), and libwayland then
/// prints "error: XDG_RUNTIME_DIR is invalid or not set in the environment." twice where
/// that variable is unset (containers, CI, ssh): a successful first render that looks like
/// a failure. Where neither it nor WAYLAND_DISPLAY is set there is no compositor to reach,
/// so pointing it at a folder that cannot exist makes the connection fail silently.
#[allow(unsafe_code)]
fn keep_the_display_stack_quiet() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("WAYLAND_DISPLAY").is_none()
    {
        // SAFETY: called first thing in main, before any thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", "/nonexistent/prism-headless") };
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let gpu_options = GpuOptions {
        backend: cli.backend.clone(),
        adapter: cli.adapter.clone(),
        cache_dir: if cli.no_pipeline_cache {
            None
        } else {
            cli.cache_dir
                .clone()
                .or_else(prism::render::device::default_cache_dir)
        },
    };
    match cli.command {
        Command::Render(args) => cli::render::run(&args, &gpu_options),
        Command::Shader(args) => cli::shader::run(&args),
        Command::Info => cli::info::run(&gpu_options),
        Command::Converge(args) => cli::converge::run(&args, &gpu_options),
        Command::Merge(args) => cli::merge::run(&args),
        Command::Diff(args) => cli::diff::run(&args),
        #[cfg(feature = "preview")]
        Command::Preview(args) => cli::preview::run(args, &gpu_options),
        #[cfg(not(feature = "preview"))]
        Command::Preview { .. } => cli::preview_not_built(),
        Command::Bench { what } => cli::bench::run(what, &gpu_options),
    }
}
