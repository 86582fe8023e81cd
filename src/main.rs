//! The `prism` command line: argument parsing and reporting only; the work is in the library.

mod bench_cli;

use anyhow::Context;
use clap::{Parser, Subcommand};
use prism::render::{Gpu, GpuOptions, RenderOptions};
use prism::shader::Kernel;
use prism::{Error, Prepared};
use prism::{report, say};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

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
    Render {
        /// The scene file (TOML; docs/scene-format.md).
        scene: PathBuf,
        /// The image to write: .png (8-bit sRGB) or .exr (linear float).
        #[arg(short, long, default_value = "out.png")]
        output: PathBuf,
        /// Image width in pixels (replaces camera.width; the field of view keeps its height).
        #[arg(long)]
        width: Option<u32>,
        /// Image height in pixels (replaces camera.height).
        #[arg(long)]
        height: Option<u32>,
        /// Samples per pixel (replaces render.spp; with a stop rule, the cap).
        #[arg(long)]
        spp: Option<u32>,
        /// Random seed (replaces render.seed): the same seed gives the same image.
        #[arg(long)]
        seed: Option<u32>,
        /// Side of the square tile one dispatch renders (does not change the image).
        #[arg(long, default_value_t = 256)]
        tile: u32,
        /// Write run statistics as JSON.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// Use the shader with every feature instead of the scene's specialised one.
        #[arg(long)]
        full_shader: bool,
        /// Pixel sampler: sobol (default), center, grid, random, jittered, poisson or adaptive.
        #[arg(long)]
        sampler: Option<prism::scene::SamplerKind>,
        /// The tree the shader walks: binary or wide (replaces the scene's `render.bvh`).
        #[arg(long)]
        bvh: Option<prism::scene::BvhKind>,
        /// Adaptive sampler: a pixel stops once its neighbourhood's estimated standard error
        /// is at most this (default: --target-error if given, else the scene's).
        #[arg(long)]
        adaptive_threshold: Option<f64>,
        /// Reconstruction filter: box, tent or gaussian.
        #[arg(long)]
        filter: Option<prism::scene::FilterKind>,
        /// Keep adding passes until the estimated RMSE is at most this (--spp is the cap).
        #[arg(long)]
        target_error: Option<f64>,
        /// Keep adding passes until this many seconds have passed (--spp is the cap).
        #[arg(long)]
        time_limit: Option<f64>,
        /// Reflection/refraction bounces (0: no secondary rays).
        #[arg(long)]
        max_depth: Option<u32>,
        /// Save the accumulation here periodically, at the end and on Ctrl-C.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Seconds between checkpoint saves.
        #[arg(long, default_value_t = 60.0)]
        checkpoint_every: f64,
        /// Continue the render saved in this checkpoint (same scene and settings).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Render only sample indices A..B (a shard; see `prism merge`).
        #[arg(long, value_name = "A..B")]
        samples: Option<String>,
        /// Render only the pixels x, y, width, height (a shard).
        #[arg(long, value_name = "X,Y,W,H", value_delimiter = ',')]
        tile_region: Vec<u32>,
        /// Write the raw accumulation here instead of an image (for `prism merge`).
        #[arg(long)]
        partial: Option<PathBuf>,
        /// Render frames A..B of the scene's camera path; `####` in -o (and --partial,
        /// --stats) becomes the frame number, else `_NNNN` goes before the extension.
        #[arg(long, value_name = "A..B")]
        frames: Option<String>,
        /// Extra image: `--aov spp FILE.png` writes the per-pixel sample count.
        #[arg(long, num_args = 2, value_names = ["KIND", "FILE"])]
        aov: Vec<String>,
    },
    /// Print the assembled WGSL a scene gets.
    Shader {
        /// The scene file.
        scene: PathBuf,
        /// Print the `trace` API kernel instead of the renderer.
        #[arg(long)]
        trace: bool,
    },
    /// List the GPU adapters, their limits and features.
    Info,
    /// Error against time: render at 1, 2, 4, ... spp per sampler against a reference and
    /// write DIR/convergence.csv and DIR/convergence.png.
    #[command(allow_negative_numbers = true)]
    Converge {
        /// The scene file.
        scene: PathBuf,
        /// Linear EXR reference; rendered (and saved to DIR/reference.exr) when absent.
        #[arg(long)]
        reference: Option<PathBuf>,
        /// Samples per pixel of a rendered reference (sobol, another seed).
        #[arg(long, default_value_t = 4096)]
        reference_spp: u32,
        /// Comma-separated samplers.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "sobol,random,jittered,poisson,adaptive"
        )]
        samplers: Vec<prism::scene::SamplerKind>,
        /// Largest sample count (powers of two from 1).
        #[arg(long, default_value_t = 256)]
        max_spp: u32,
        #[arg(long)]
        width: Option<u32>,
        #[arg(long)]
        height: Option<u32>,
        #[arg(long, default_value = "convergence")]
        out: PathBuf,
    },
    /// Combine partial renders (`--partial`) into one image.
    Merge {
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        stats: Option<PathBuf>,
    },
    /// Compare two images (PNG or EXR); exit status 1 when the difference passes the threshold.
    // A negative value reaches the option (and its check), not the scene argument.
    #[command(allow_negative_numbers = true)]
    Diff {
        /// The reference image (PNG or EXR).
        a: PathBuf,
        /// The image compared with it (same size).
        b: PathBuf,
        /// rmse (lower is closer), psnr in dB (higher is closer) or flip (mean LDR FLIP,
        /// perceptual, 0 = identical; the first image is the reference).
        #[arg(long, default_value = "rmse")]
        metric: prism::metrics::Metric,
        /// Fail (exit 1) when rmse or flip is above, or psnr below, this value.
        #[arg(long)]
        threshold: Option<f64>,
        /// Write a per-pixel error image.
        #[arg(long)]
        heatmap: Option<PathBuf>,
    },
    /// A window that refines the render while you move the camera (X11; see README).
    // A negative value reaches the option (and its check), not the scene argument.
    #[command(allow_negative_numbers = true)]
    Preview {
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
    },
    /// Benchmarks (figures live here, never in timed tests): `suite` (the default), `trace`
    /// and `specialisation`.
    Bench {
        #[command(subcommand)]
        what: Option<BenchCommand>,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// The scenes of scenes/bench/ (and the generated 1M-triangle mesh) at a fixed size
    /// and spp: Mrays/s overall and per ray kind, BVH build, pipeline creation, memory.
    Suite(bench_cli::SuiteArgs),
    /// The documented camera's 2^20 rays (and shadow and bounce rays from its hits)
    /// through the trace API against the bunny and the 1M-triangle mesh.
    Trace(bench_cli::TraceArgs),
    /// Specialised vs full shader: compile and render time.
    Specialisation {
        /// Scenes to measure.
        #[arg(default_values = ["scenes/minimal.toml", "scenes/showcase.toml"])]
        scenes: Vec<PathBuf>,
        #[arg(long, default_value_t = 256)]
        size: u32,
        #[arg(long, default_value_t = 4)]
        spp: u32,
        /// Repeats per variant (the median is reported).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Write the rows as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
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
        Command::Info => info(&gpu_options),
        Command::Merge {
            parts,
            output,
            stats,
        } => merge(&parts, &output, stats.as_deref()),
        Command::Converge {
            scene,
            reference,
            reference_spp,
            samplers,
            max_spp,
            width,
            height,
            out,
        } => converge(&ConvergeArgs {
            scene: &scene,
            reference: reference.as_deref(),
            reference_spp,
            samplers: &samplers,
            max_spp,
            width,
            height,
            out: &out,
            gpu_options: &gpu_options,
        }),
        Command::Diff {
            a,
            b,
            metric,
            threshold,
            heatmap,
        } => diff(&a, &b, metric, threshold, heatmap.as_deref()),
        Command::Preview {
            scene,
            width,
            height,
            frames,
            screenshot,
            frame_ms,
            auto_orbit,
        } => {
            if width == 0 || height == 0 || width > 8192 || height > 8192 {
                return Err(Error::Usage(format!(
                    "preview size {width}x{height}: expected 1..=8192 on each side"
                ))
                .into());
            }
            prism::output::check_outputs(&[("--screenshot", screenshot.as_path())])?;
            prism::preview::run(
                open_gpu(&gpu_options)?,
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
        Command::Bench { what } => match what {
            None => bench_cli::suite(&gpu_options, &Default::default()),
            Some(BenchCommand::Suite(args)) => bench_cli::suite(&gpu_options, &args),
            Some(BenchCommand::Trace(args)) => bench_cli::trace(&gpu_options, &args),
            Some(BenchCommand::Specialisation {
                scenes,
                size,
                spp,
                repeats,
                json,
            }) => bench(
                &scenes,
                &gpu_options,
                size,
                spp,
                repeats.max(1),
                json.as_deref(),
            ),
        },
        Command::Shader { scene, trace } => {
            let scene = prism::scene::load(&scene)?;
            let features = prism::gpu::flatten::scene_features(&scene);
            let kernel = if trace { Kernel::Trace } else { Kernel::Render };
            print!("{}", prism::shader::assemble(features, kernel));
            Ok(())
        }
        Command::Render {
            scene,
            output,
            width,
            height,
            spp,
            seed,
            tile,
            stats,
            full_shader,
            sampler,
            bvh,
            adaptive_threshold,
            filter,
            max_depth,
            aov,
            target_error,
            time_limit,
            checkpoint,
            checkpoint_every,
            resume,
            samples,
            tile_region,
            partial,
            frames,
        } => {
            let args = RenderArgs {
                scene_path: &scene,
                output: &output,
                width,
                height,
                spp,
                seed,
                tile,
                stats: stats.as_deref(),
                full_shader,
                sampler,
                bvh,
                adaptive_threshold,
                filter,
                max_depth,
                aov: &aov,
                target_error,
                time_limit,
                checkpoint: checkpoint.as_deref(),
                checkpoint_every,
                resume: resume.as_deref(),
                samples: samples.as_deref(),
                tile_region: &tile_region,
                partial: partial.as_deref(),
                frames: frames.as_deref(),
            };
            render(&args, &gpu_options)
        }
    }
}

/// Opens the device, warning once on stderr when it is an outdated software driver.
fn open_gpu(options: &GpuOptions) -> prism::Result<Gpu> {
    let gpu = Gpu::new(options)?;
    if let Some(warning) = prism::render::device::outdated_driver_warning(&gpu.info) {
        report!("warning: {warning}");
    }
    Ok(gpu)
}

fn info(options: &GpuOptions) -> anyhow::Result<()> {
    let adapters = prism::render::list_adapters(options.backend.as_deref())?;
    if adapters.is_empty() {
        return Err(Error::NoGpu(prism::render::device::NO_ADAPTER_HINT.into()).into());
    }
    for a in adapters {
        let i = &a.info;
        say!(
            "{} ({:?}, {:?}) driver {} {}",
            i.name,
            i.device_type,
            i.backend,
            i.driver,
            i.driver_info
        );
        if let Some(warning) = prism::render::device::outdated_driver_warning(i) {
            say!("  warning: {warning}");
        }
        let l = &a.limits;
        say!(
            "  max_storage_buffer_binding_size {}",
            l.max_storage_buffer_binding_size
        );
        say!("  max_buffer_size {}", l.max_buffer_size);
        say!(
            "  max_compute_workgroup_size {}x{}x{}, invocations {}",
            l.max_compute_workgroup_size_x,
            l.max_compute_workgroup_size_y,
            l.max_compute_workgroup_size_z,
            l.max_compute_invocations_per_workgroup
        );
        say!(
            "  max_compute_workgroups_per_dimension {}",
            l.max_compute_workgroups_per_dimension
        );
        say!("  max_texture_dimension_2d {}", l.max_texture_dimension_2d);
        let most = prism::render::tracer::max_film_pixels(l);
        let side = (most as f64).sqrt().floor();
        say!(
            "  largest render: {most} pixels (e.g. {side}x{side}; larger images as --tile-region shards)"
        );
        let mut names: Vec<String> = a
            .features
            .iter_names()
            .map(|(name, _)| name.to_lowercase())
            .collect();
        names.sort();
        say!("  features: {}", names.join(", "));
    }
    Ok(())
}

fn merge(parts: &[PathBuf], output: &Path, stats: Option<&Path>) -> anyhow::Result<()> {
    let mut outputs = vec![("-o", output)];
    outputs.extend(stats.map(|p| ("--stats", p)));
    prism::output::check_outputs(&outputs)?;
    let loaded = parts
        .iter()
        .map(|p| prism::render::checkpoint::Checkpoint::load(p))
        .collect::<prism::Result<Vec<_>>>()?;
    let merged = prism::render::merge::merge(&loaded, parts)?;
    for gap in &merged.gaps {
        report!("warning: {gap}");
    }
    let acc = &merged.accumulation;
    prism::output::write_image(output, acc.width, acc.height, &acc.mean())?;
    report!(
        "merged {} partials: {}x{}, {} rays, estimated RMSE {:.5}",
        parts.len(),
        acc.width,
        acc.height,
        acc.rays.total(),
        acc.estimated_rmse
    );
    if let Some(path) = stats {
        let json = serde_json::json!({
            "partials": parts,
            "width": acc.width,
            "height": acc.height,
            "samples": merged.samples,
            "rays": acc.rays.total(),
            "rays_by_kind": acc.rays,
            "seconds": acc.seconds,
            "estimated_rmse": acc.estimated_rmse,
            "gaps": merged.gaps,
        });
        write_json(path, &json)?;
    }
    Ok(())
}

struct ConvergeArgs<'a> {
    scene: &'a Path,
    reference: Option<&'a Path>,
    reference_spp: u32,
    samplers: &'a [prism::scene::SamplerKind],
    max_spp: u32,
    width: Option<u32>,
    height: Option<u32>,
    out: &'a Path,
    gpu_options: &'a GpuOptions,
}

fn converge(args: &ConvergeArgs) -> anyhow::Result<()> {
    if args.max_spp == 0 {
        return Err(Error::Usage("--max-spp must be at least 1".into()).into());
    }
    // The study's folder first: its files are checked before hours of rendering.
    std::fs::create_dir_all(args.out).map_err(|e| Error::Output {
        path: args.out.to_path_buf(),
        message: format!("--out: cannot create the folder: {e}"),
    })?;
    let csv = args.out.join("convergence.csv");
    let plot = args.out.join("convergence.png");
    let reference_out = args.out.join("reference.exr");
    let mut outputs = vec![("--out", csv.as_path()), ("--out", plot.as_path())];
    if args.reference.is_none() {
        outputs.push(("--out", reference_out.as_path()));
    }
    prism::output::check_outputs(&outputs)?;
    let prepared = Prepared::new(load_scene(args.scene)?);
    let gpu = open_gpu(args.gpu_options)?;
    let mut base = RenderOptions::from_scene(&prepared.scene);
    base.width = args.width.unwrap_or(base.width);
    base.height = args.height.unwrap_or(base.height);
    let reference = match args.reference {
        Some(path) => {
            let (w, h, pixels) = prism::output::read_image(path)?;
            if (w, h) != (base.width, base.height) {
                return Err(Error::Usage(format!(
                    "{}: the reference is {w}x{h}, the study renders {}x{}",
                    path.display(),
                    base.width,
                    base.height
                ))
                .into());
            }
            pixels
        }
        None => {
            report!(
                "rendering the reference at {} spp (sobol)...",
                args.reference_spp
            );
            let options = RenderOptions {
                spp: args.reference_spp,
                sampler: prism::scene::SamplerKind::Sobol,
                seed: base.seed.wrapping_add(0x5eed),
                ..base.clone()
            };
            let acc = prepared.render(&gpu, &options, &mut |_, _| {})?;
            let pixels = acc.mean();
            prism::output::write_image(&reference_out, base.width, base.height, &pixels)?;
            pixels
        }
    };
    let spps: Vec<u32> = std::iter::successors(Some(1u32), |s| s.checked_mul(2))
        .take_while(|s| *s <= args.max_spp.max(1))
        .collect();
    let rows = prism::converge::converge(
        &gpu,
        &prepared,
        &base,
        &reference,
        args.samplers,
        &spps,
        &mut |r| {
            report!(
                "{:>9} {:>5} spp  {:>8.3} s  RMSE {:.5}  estimated {:.5}",
                r.sampler,
                r.spp,
                r.seconds,
                r.rmse,
                r.estimated_rmse
            );
        },
    )?;
    prism::converge::write_csv(&csv, &rows)?;
    let title = format!(
        "{}: error against time ({}x{})",
        args.scene.display(),
        base.width,
        base.height
    );
    prism::converge::plot(&plot, &rows, &title)?;
    say!("| sampler | spp | seconds | RMSE | estimated RMSE | efficiency 1/(MSE·s) |");
    say!("|---|---:|---:|---:|---:|---:|");
    for r in rows.iter().filter(|r| [1, 4, 16, 64, 256].contains(&r.spp)) {
        say!(
            "| {} | {} | {:.3} | {:.5} | {:.5} | {:.3e} |",
            r.sampler,
            r.spp,
            r.seconds,
            r.rmse,
            r.estimated_rmse,
            r.efficiency
        );
    }
    report!(
        "wrote {}/convergence.csv and convergence.png",
        args.out.display()
    );
    Ok(())
}

/// A comparison that passed its threshold: exit status 1, with the figure printed.
#[derive(Debug)]
struct DiffFailed(String);

impl std::fmt::Display for DiffFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DiffFailed {}

fn diff(
    a: &Path,
    b: &Path,
    metric: prism::metrics::Metric,
    threshold: Option<f64>,
    heatmap: Option<&Path>,
) -> anyhow::Result<()> {
    use prism::metrics::{Metric, psnr, rmse};
    if let Some(t) = threshold.filter(|t| !t.is_finite()) {
        return Err(Error::Usage(format!(
            "--threshold {t}: expected a finite number (a NaN threshold would pass every image)"
        ))
        .into());
    }
    if let Some(path) = heatmap {
        prism::output::check_outputs(&[("--heatmap", path)])?;
    }
    let input = prism::metrics::load_pair(a, b)?;
    // An image holding NaN or Inf is broken whatever it is compared with: it fails, rather
    // than passing a threshold test that NaN always passes.
    for (path, pixels) in [(a, &input.a), (b, &input.b)] {
        let bad: Vec<usize> = pixels
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.iter().all(|c| c.is_finite()))
            .map(|(i, _)| i)
            .collect();
        if let Some(&first) = bad.first() {
            let w = input.width as usize;
            return Err(DiffFailed(format!(
                "{}: {} pixels hold NaN or Inf (the first at {}, {}); a broken image fails every comparison",
                path.display(),
                bad.len(),
                first % w,
                first / w
            ))
            .into());
        }
    }
    let e = rmse(&input.a, &input.b);
    let flip = (metric == Metric::Flip).then(|| {
        // FLIP judges displayed images: linear (EXR) values are shown as a PNG would be.
        let display = |img: &[[f32; 3]]| -> Vec<[f32; 3]> {
            match input.space {
                "srgb" => img.to_vec(),
                _ => img
                    .iter()
                    .map(|p| p.map(|c| prism::output::linear_to_srgb(c.clamp(0.0, 1.0))))
                    .collect(),
            }
        };
        let (w, h) = (input.width as usize, input.height as usize);
        prism::metrics::flip_map(
            &display(&input.a),
            &display(&input.b),
            w,
            h,
            prism::metrics::DEFAULT_PPD,
        )
    });
    let (name, value, over) = match (metric, &flip) {
        (Metric::Psnr, _) => {
            let p = psnr(&input.a, &input.b, 1.0);
            ("PSNR", p, threshold.is_some_and(|t| p < t))
        }
        (Metric::Flip, Some(map)) => {
            let mean = map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64;
            ("FLIP", mean, threshold.is_some_and(|t| mean > t))
        }
        _ => ("RMSE", e, threshold.is_some_and(|t| e > t)),
    };
    let unit = if metric == Metric::Psnr { " dB" } else { "" };
    say!(
        "{name} {value:.6}{unit} ({}x{}, {} values)",
        input.width,
        input.height,
        input.space
    );
    if let Some(path) = heatmap {
        let scale = match (metric, threshold) {
            (Metric::Rmse, Some(t)) => t as f32 * 4.0,
            _ => input
                .a
                .iter()
                .zip(&input.b)
                .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
                .fold(0.0, f32::max),
        };
        let map = match &flip {
            Some(errors) => prism::metrics::error_ramp(errors, 1.0),
            None => prism::metrics::heatmap(&input.a, &input.b, scale),
        };
        prism::output::write_image(path, input.width, input.height, &map)?;
    }
    // PSNR is +inf for identical images; anything else not finite means a broken input.
    let identical = metric == Metric::Psnr && value == f64::INFINITY;
    if !value.is_finite() && !identical {
        return Err(DiffFailed(format!(
            "{name} is {value}: the comparison has no meaning, so it fails"
        ))
        .into());
    }
    if over {
        return Err(DiffFailed(format!(
            "{name} {value:.6}{unit} is past the threshold {}",
            threshold.unwrap_or_default()
        ))
        .into());
    }
    Ok(())
}

fn bench(
    scenes: &[PathBuf],
    gpu_options: &GpuOptions,
    size: u32,
    spp: u32,
    repeats: usize,
    json: Option<&Path>,
) -> anyhow::Result<()> {
    let paths: Vec<&Path> = scenes.iter().map(PathBuf::as_path).collect();
    let rows = prism::bench::specialisation(&paths, gpu_options, size, spp, repeats)?;
    say!("| scene | shader | WGSL bytes | compile s | render s ({size}², {spp} spp) |");
    say!("|---|---|---:|---:|---:|");
    for r in &rows {
        say!(
            "| {} | {} | {} | {:.3} | {:.3} |",
            r.scene,
            r.shader,
            r.wgsl_bytes,
            r.compile_seconds,
            r.render_seconds
        );
    }
    for pair in rows.chunks(2) {
        if let [s, f] = pair {
            say!(
                "{}: full / specialised = {:.2}× compile, {:.2}× render",
                s.scene,
                f.compile_seconds / s.compile_seconds,
                f.render_seconds / s.render_seconds
            );
        }
    }
    if let Some(path) = json {
        write_json(path, &rows)?;
    }
    Ok(())
}

/// Smallest error a render may be asked to reach: the film's f32 sums round each sample by
/// about 6e-8 of its value, so estimates below about 1e-6 of a unit-bright image say more
/// about rounding than about noise, and such a target would only ever stop at the cap.
const MIN_ERROR_TARGET: f64 = 1e-6;

/// Checks an error target (`--target-error`, `--adaptive-threshold`) and makes it f32.
fn error_target(option: &'static str) -> impl Fn(f64) -> prism::Result<f32> {
    move |e| {
        if !(e > 0.0 && e.is_finite()) {
            return Err(Error::Usage(format!(
                "{option} {e}: expected a positive number"
            )));
        }
        if e < MIN_ERROR_TARGET {
            return Err(Error::Usage(format!(
                "{option} {e:e}: below {MIN_ERROR_TARGET:e}, where the f32 film's rounding (about 6e-8 per sample) outweighs the noise an estimate could measure; ask for at least {MIN_ERROR_TARGET:e}"
            )));
        }
        Ok(e as f32)
    }
}

/// The sample cap of a render that stops on --target-error or --time-limit.
const EARLY_STOP_SPP_CAP: u32 = 1 << 16;

struct RenderArgs<'a> {
    scene_path: &'a Path,
    output: &'a Path,
    width: Option<u32>,
    height: Option<u32>,
    spp: Option<u32>,
    seed: Option<u32>,
    tile: u32,
    stats: Option<&'a Path>,
    full_shader: bool,
    sampler: Option<prism::scene::SamplerKind>,
    bvh: Option<prism::scene::BvhKind>,
    adaptive_threshold: Option<f64>,
    filter: Option<prism::scene::FilterKind>,
    max_depth: Option<u32>,
    aov: &'a [String],
    target_error: Option<f64>,
    time_limit: Option<f64>,
    checkpoint: Option<&'a Path>,
    checkpoint_every: f64,
    resume: Option<&'a Path>,
    samples: Option<&'a str>,
    tile_region: &'a [u32],
    partial: Option<&'a Path>,
    frames: Option<&'a str>,
}

fn render(args: &RenderArgs, gpu_options: &GpuOptions) -> anyhow::Result<()> {
    let spp_image = match args.aov {
        [] => None,
        [kind, file] if kind == "spp" => Some(PathBuf::from(file)),
        [kind, _] => {
            return Err(Error::Usage(format!("--aov: unknown kind {kind:?}: expected spp")).into());
        }
        _ => return Err(Error::Usage("--aov takes a kind and a file".into()).into()),
    };
    // Every file this render will write, checked before any work: a render that could
    // only fail at the end is refused at the start. With --frames the first frame's names
    // stand for all (they share folders).
    let first_frame = args
        .frames
        .and_then(|r| r.split_once(".."))
        .and_then(|(a, _)| a.trim().parse::<u32>().ok());
    let named = |p: &Path| match first_frame {
        Some(frame) => frame_path(p, frame),
        None => p.to_path_buf(),
    };
    let mut outputs: Vec<(&str, PathBuf)> = Vec::new();
    match args.partial {
        Some(p) => outputs.push(("--partial", named(p))),
        None => outputs.push(("-o", named(args.output))),
    }
    outputs.extend(args.stats.map(|p| ("--stats", named(p))));
    outputs.extend(spp_image.as_deref().map(|p| ("--aov spp", named(p))));
    outputs.extend(args.checkpoint.map(|p| ("--checkpoint", p.to_path_buf())));
    let outputs: Vec<(&str, &Path)> = outputs.iter().map(|(o, p)| (*o, p.as_path())).collect();
    prism::output::check_outputs(&outputs)?;
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png") | Some("exr")) {
        return Err(Error::Usage(format!(
            "{}: output must end in .png or .exr",
            args.output.display()
        ))
        .into());
    }
    for (name, v) in [
        ("--width", args.width),
        ("--height", args.height),
        ("--spp", args.spp),
        ("--tile", Some(args.tile)),
    ] {
        if v == Some(0) {
            return Err(Error::Usage(format!("{name} must be at least 1")).into());
        }
    }
    for (name, v) in [("--width", args.width), ("--height", args.height)] {
        if v.is_some_and(|v| v > prism::scene::MAX_IMAGE_SIDE) {
            return Err(Error::Usage(format!(
                "{name} must be at most {}",
                prism::scene::MAX_IMAGE_SIDE
            ))
            .into());
        }
    }
    let setup_start = Instant::now();
    let mut scene = load_scene(args.scene_path)?;
    if let Some(bvh) = args.bvh {
        scene.render.bvh = bvh;
    }
    let mut prepared = Prepared::new(scene);
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.width = args.width.unwrap_or(options.width);
    options.height = args.height.unwrap_or(options.height);
    options.spp = args.spp.unwrap_or(options.spp);
    options.seed = args.seed.unwrap_or(options.seed);
    options.tile_size = args.tile;
    options.full_shader = args.full_shader;
    options.sampler = args.sampler.unwrap_or(options.sampler);
    options.filter = args.filter.unwrap_or(options.filter);
    options.max_depth = args.max_depth.unwrap_or(options.max_depth);
    if let Some(range) = args.samples {
        let parsed = range.split_once("..").and_then(|(a, b)| {
            Some((a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?))
        });
        let Some((a, b)) = parsed.filter(|(a, b)| a < b) else {
            return Err(Error::Usage(format!(
                "--samples {range:?}: expected A..B with A < B, e.g. 0..64"
            ))
            .into());
        };
        options.first_sample = a;
        options.sample_end = Some(b);
    }
    match *args.tile_region {
        [] => {}
        [x, y, w, h] => options.region = Some([x, y, w, h]),
        _ => {
            return Err(
                Error::Usage("--tile-region takes four numbers: x,y,width,height".into()).into(),
            );
        }
    }
    options.checkpoint = args.checkpoint.map(Path::to_path_buf);
    options.checkpoint_seconds = args.checkpoint_every.max(0.0);
    if let Some(path) = args.resume {
        options.resume = Some(std::sync::Arc::new(
            prism::render::checkpoint::Checkpoint::load(path)?,
        ));
    }
    // Ctrl-C, SIGTERM (timeout, docker stop, schedulers) and SIGHUP finish the current
    // pass, then save the checkpoint and the image.
    let (interrupt, stop_signal) = install_stop_signals()?;
    options.interrupt = Some(interrupt);
    options.target_error = args
        .target_error
        .map(error_target("--target-error"))
        .transpose()?;
    options.time_limit = args.time_limit;
    if args.time_limit.is_some_and(|t| !(t > 0.0 && t.is_finite())) {
        return Err(
            Error::Usage("--time-limit must be a positive number of seconds".into()).into(),
        );
    }
    if let Some(t) = args.adaptive_threshold {
        options.adaptive_threshold = error_target("--adaptive-threshold")(t)?;
    } else if let Some(t) = options.target_error {
        options.adaptive_threshold = t;
    }
    if (args.target_error.is_some() || args.time_limit.is_some()) && args.spp.is_none() {
        // With a stop rule the sample count is only a cap.
        options.spp = EARLY_STOP_SPP_CAP;
    }
    options.validate()?;
    if let Some(message) = prepared.scene.chain_gain_error(options.max_depth) {
        return Err(Error::Usage(message).into());
    }
    if let (Some(path), Some(checkpoint)) = (args.resume, &options.resume) {
        options
            .check_resume(&options.identity(&prepared.scene), checkpoint)
            .map_err(|e| Error::Usage(format!("--resume {}: {e}", path.display())))?;
    }

    let gpu = open_gpu(gpu_options)?;
    let max_side = gpu
        .device
        .limits()
        .max_texture_dimension_2d
        .max(prism::scene::MAX_IMAGE_SIDE);
    if options.width > max_side || options.height > max_side {
        return Err(Error::Usage(format!(
            "image {}x{} exceeds the largest supported side {max_side}",
            options.width, options.height
        ))
        .into());
    }
    // A one-pixel render compiles the pipeline and runs it once: some drivers (lavapipe)
    // compile lazily at the first dispatch, and that belongs to setup, not render time.
    prepared.render(&gpu, &options.warm_up(), &mut |_, _| {})?;
    let setup_seconds = setup_start.elapsed().as_secs_f64();

    let frames = match args.frames {
        None => None,
        Some(range) => {
            let total = prepared.scene.animation.as_ref().map_or(1, |a| a.frames);
            let parsed = range.split_once("..").and_then(|(a, b)| {
                Some((a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?))
            });
            match parsed.filter(|(a, b)| a < b && *b <= total) {
                Some((a, b)) => Some(a..b),
                None => return Err(Error::Usage(format!(
                    "--frames {range:?}: expected A..B with A < B <= {total} (the scene's frames)"
                ))
                .into()),
            }
        }
    };
    let base_seed = options.seed;
    for frame in frames.clone().unwrap_or(0..1) {
        let per_frame = |p: Option<&Path>| {
            p.map(|p| {
                if frames.is_some() {
                    frame_path(p, frame)
                } else {
                    p.to_path_buf()
                }
            })
        };
        let output = per_frame(Some(args.output)).expect("an output path");
        let partial = per_frame(args.partial);
        let stats = per_frame(args.stats);
        let spp_frame = per_frame(spp_image.as_deref());
        if frames.is_some() {
            prepared.scene.camera = prepared.scene.camera_at(frame);
            // Each frame its own noise, reproducibly.
            options.seed = base_seed.wrapping_add(frame.wrapping_mul(0x9e37_79b9));
        }
        let bar = indicatif::ProgressBar::new(1);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} dispatches, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let image = prepared.render(&gpu, &options, &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        })?;
        bar.finish_and_clear();

        match partial.as_deref() {
            Some(path) => image
                .checkpoint(&options.identity(&prepared.scene))
                .save(path)?,
            // A tile writes its own pixels (the region's size), an image the whole.
            None => {
                let (w, h) = image.film_size();
                prism::output::write_image(output.as_path(), w, h, &image.mean())?
            }
        }
        let taken_most = image.sum.iter().map(|s| s[3]).fold(0.0, f32::max);
        if let Some(path) = &spp_frame {
            let is_exr = path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
            // EXR: the counts themselves. PNG: scaled so the most-sampled pixel is white,
            // stored linearly so the 8-bit value is proportional to the count.
            let scale = 1.0 / taken_most.max(1.0);
            let counts: Vec<[f32; 3]> = image
                .sum
                .iter()
                .map(|s| match is_exr {
                    true => [s[3]; 3],
                    false => [prism::output::srgb_to_linear(s[3] * scale); 3],
                })
                .collect();
            let (w, h) = image.film_size();
            prism::output::write_image(path, w, h, &counts)?;
            if !is_exr {
                report!(
                    "wrote {}: samples per pixel, white = {taken_most} (8-bit value × {:.3} = samples)",
                    path.display(),
                    taken_most / 255.0
                );
            }
        }
        // This run's share: a resumed render's totals include the run it continues.
        let (earlier_seconds, earlier_rays) = options
            .resume
            .as_ref()
            .map_or((0.0, 0), |c| (c.seconds, c.rays.total()));
        let seconds = image.seconds - earlier_seconds;
        let rays = image.rays.total() - earlier_rays;
        let mrays = rays as f64 / seconds.max(1e-9) / 1e6;
        let frame_label = match &frames {
            Some(range) => format!(
                "frame {frame} ({} of {}): ",
                frame - range.start + 1,
                range.len()
            ),
            None => String::new(),
        };
        let written = partial.as_deref().unwrap_or(output.as_path());
        let (fw, fh) = image.film_size();
        let samples = if options.sample_end.is_some() || options.first_sample > 0 {
            format!(
                "samples {}..{} of {}",
                image.sample_begin, image.samples_done, options.spp
            )
        } else if image.stopped_by != prism::render::StopReason::SamplesDone
            || options.sampler == prism::scene::SamplerKind::Adaptive
        {
            format!("{:.1} spp (at most {})", image.mean_spp(), options.spp)
        } else {
            format!("{} spp", options.spp)
        };
        report!(
            "{frame_label}wrote {}: {fw}x{fh}, {samples}, {seconds:.3} s{}, {mrays:.2} Mrays/s ({rays} rays), setup {setup_seconds:.3} s, {}",
            written.display(),
            if earlier_seconds > 0.0 {
                format!(" (+{earlier_seconds:.3} s before the resume)")
            } else {
                String::new()
            },
            gpu.adapter_name()
        );
        let estimate = if image.estimated_rmse.is_finite() {
            format!("{:.5}", image.estimated_rmse)
        } else {
            "unknown (a pixel needs 2 samples to estimate its error)".into()
        };
        report!(
            "estimated RMSE {estimate}, mean {:.1} spp; stopped: {}",
            image.mean_spp(),
            image.stopped_by.describe()
        );
        if image.stopped_by == prism::render::StopReason::Interrupted {
            let signal = stop_signal.load(std::sync::atomic::Ordering::Relaxed) as i32;
            report!(
                "interrupted by {} after {} samples per pixel; {} written{}",
                signal_name(signal),
                image.samples_done,
                if partial.is_some() {
                    "partial"
                } else {
                    "image"
                },
                if options.checkpoint.is_some() && image.checkpoint_error.is_none() {
                    ", checkpoint saved (continue with --resume)"
                } else {
                    ""
                }
            );
        }
        if image.rays.nan_samples > 0 {
            let first = image.rays.first_nan_pixel.map_or(String::new(), |[x, y]| {
                format!(" (first at pixel {x}, {y})")
            });
            report!(
                "warning: {} samples were NaN/Inf and left out of the image{first}",
                image.rays.nan_samples
            );
        }
        if let Some(path) = stats.as_deref() {
            let stats = serde_json::json!({
                "scene": args.scene_path,
                "output": output.as_path(),
                "width": image.width,
                "height": image.height,
                "spp": options.spp,
                "sampler": options.sampler.name(),
                "filter": options.filter.name(),
                "mean_spp": image.mean_spp(),
                "estimated_rmse": image.estimated_rmse,
                "stopped_by": image.stopped_by,
                "seed": options.seed,
                "seconds": image.seconds,
                "setup_seconds": setup_seconds,
                "bvh_build_seconds": prepared.gpu.bvh_stats.build_seconds,
                "rays": rays,
                "rays_by_kind": image.rays,
                "mrays_per_s": mrays,
                "nan_samples": image.rays.nan_samples,
                "first_nan_pixel": image.rays.first_nan_pixel,
                "max_depth": options.max_depth,
                "pruned_branches": image.rays.pruned_branches,
                "dropped_branches": image.rays.dropped_branches,
                "rays_per_pixel": rays as f64 / (image.width as f64 * image.height as f64),
                "adapter": gpu.adapter_name(),
                "bvh_nodes": prepared.gpu.bvh_stats.nodes,
                "bvh_depth": prepared.gpu.bvh_stats.depth,
                "sah_cost": prepared.gpu.bvh_stats.sah_cost,
                "primitives": prepared.gpu.bvh_primitives + prepared.gpu.shapes.len() - prepared.gpu.bounded_shape_count as usize,
                "triangles": prepared.scene.triangle_count(),
                "dropped_triangles": prepared.scene.dropped_triangles,
                "gpu_scene_bytes": prepared.gpu.buffer_bytes(),
                "features": prepared.gpu.features.names(),
                "shader_features": options.shader_features(&prepared.gpu).names(),
                "dispatches": image.dispatches,
            });
            write_json(path, &stats)?;
        }
        if let Some(error) = &image.checkpoint_error {
            return Err(Error::Output {
                path: options.checkpoint.clone().unwrap_or_default(),
                message: format!(
                    "the checkpoint could not be saved ({error}); the image was written"
                ),
            }
            .into());
        }
        if image.stopped_by == prism::render::StopReason::Interrupted {
            return Err(
                Interrupted(stop_signal.load(std::sync::atomic::Ordering::Relaxed) as i32).into(),
            );
        }
    }
    Ok(())
}

/// Loads a scene and shows its warnings (no lights, a missing MTL file) on stderr.
fn load_scene(path: &Path) -> prism::Result<prism::scene::Scene> {
    let scene = prism::scene::load(path)?;
    for warning in &scene.warnings {
        report!("warning: {}: {warning}", path.display());
    }
    Ok(scene)
}

/// `out_####.png` → `out_0042.png`; without a `#` run the frame goes before the extension.
fn frame_path(path: &Path, frame: u32) -> PathBuf {
    let text = path.to_string_lossy();
    if let Some(start) = text.find('#') {
        let len = text[start..].chars().take_while(|&c| c == '#').count();
        return PathBuf::from(format!(
            "{}{:0len$}{}",
            &text[..start],
            frame,
            &text[start + len..]
        ));
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}_{frame:04}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{frame:04}"),
    };
    path.with_file_name(name)
}

/// Pretty JSON, written atomically like every output.
fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value).context("encoding JSON")?;
    prism::output::write_atomically(path, |tmp| {
        std::fs::write(tmp, &text).map_err(|e| Error::Io {
            path: tmp.to_path_buf(),
            source: e,
        })
    })?;
    Ok(())
}

/// The render was stopped by a signal after saving its work: exit status 128 + the signal
/// (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP), as shells report it.
#[derive(Debug)]
struct Interrupted(i32);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted by signal {}", self.0)
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        2 => "Ctrl-C (SIGINT)",
        15 => "SIGTERM",
        1 => "SIGHUP",
        _ => "a signal",
    }
}

/// The signals that stop a render the way Ctrl-C does: the flag the render polls between
/// passes, and which signal set it. A second signal while the render is saving exits at
/// once (128 + the signal), for a user who really means it.
fn install_stop_signals() -> anyhow::Result<(
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::sync::Arc<std::sync::atomic::AtomicUsize>,
)> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let which = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(SIGINT as usize));
    #[cfg(unix)]
    let signals = [SIGINT, SIGTERM, signal_hook::consts::SIGHUP];
    #[cfg(not(unix))]
    let signals = [SIGINT, SIGTERM];
    for signal in signals {
        // Registered first, so it sees the flag as the previous signal left it.
        signal_hook::flag::register_conditional_shutdown(signal, 128 + signal, flag.clone())
            .context("installing the signal handlers")?;
        signal_hook::flag::register_usize(signal, which.clone(), signal as usize)
            .context("installing the signal handlers")?;
        signal_hook::flag::register(signal, flag.clone())
            .context("installing the signal handlers")?;
    }
    Ok((flag, which))
}

impl std::error::Error for Interrupted {}
