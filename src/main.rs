//! The `prism` command line: argument parsing and reporting only; the work is in the library.

mod bench_cli;

use anyhow::Context;
use clap::{Parser, Subcommand};
use prism::render::{Gpu, GpuOptions, RenderOptions};
use prism::shader::Kernel;
use prism::{Error, Prepared};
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
    #[arg(long, global = true, env = "PRISM_BACKEND")]
    backend: Option<String>,
    /// Use the adapter whose name contains this text (see `prism info`).
    #[arg(long, global = true, env = "PRISM_ADAPTER")]
    adapter: Option<String>,
    /// Folder for compiled pipelines (default: the user cache folder, e.g. ~/.cache/prism).
    #[arg(long, global = true, env = "PRISM_CACHE_DIR")]
    cache_dir: Option<PathBuf>,
    /// Keep no compiled pipelines on disk.
    #[arg(long, global = true)]
    no_pipeline_cache: bool,
    #[command(subcommand)]
    command: Command,
}

// Parsed once per run: the size of the render variant costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Render a scene file to an image (.png: 8-bit sRGB, .exr: linear float).
    Render {
        scene: PathBuf,
        #[arg(short, long, default_value = "out.png")]
        output: PathBuf,
        #[arg(long)]
        width: Option<u32>,
        #[arg(long)]
        height: Option<u32>,
        /// Samples per pixel.
        #[arg(long)]
        spp: Option<u32>,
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
        adaptive_threshold: Option<f32>,
        /// Reconstruction filter: box, tent or gaussian.
        #[arg(long)]
        filter: Option<prism::scene::FilterKind>,
        /// Keep adding passes until the estimated RMSE is at most this (--spp is the cap).
        #[arg(long)]
        target_error: Option<f32>,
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
        scene: PathBuf,
        /// Print the `trace` API kernel instead of the renderer.
        #[arg(long)]
        trace: bool,
    },
    /// List the GPU adapters, their limits and features.
    Info,
    /// Error against time: render at 1, 2, 4, ... spp per sampler against a reference and
    /// write DIR/convergence.csv and DIR/convergence.png.
    Converge {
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
    Diff {
        a: PathBuf,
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
    Preview {
        scene: PathBuf,
        #[arg(long, default_value_t = 640)]
        width: u32,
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
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if e.downcast_ref::<Interrupted>().is_some() {
                return ExitCode::from(130);
            }
            if let Some(failed) = e.downcast_ref::<DiffFailed>() {
                eprintln!("{failed}");
                return ExitCode::from(1);
            }
            match e.downcast_ref::<Error>() {
                // Library errors carry their whole story (path, position, cause) already.
                Some(lib) => {
                    eprintln!("error: {lib}");
                    ExitCode::from(lib.exit_code() as u8)
                }
                None => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(1)
                }
            }
        }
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
        eprintln!("warning: {warning}");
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
        println!(
            "{} ({:?}, {:?}) driver {} {}",
            i.name, i.device_type, i.backend, i.driver, i.driver_info
        );
        if let Some(warning) = prism::render::device::outdated_driver_warning(i) {
            println!("  warning: {warning}");
        }
        let l = &a.limits;
        println!(
            "  max_storage_buffer_binding_size {}",
            l.max_storage_buffer_binding_size
        );
        println!("  max_buffer_size {}", l.max_buffer_size);
        println!(
            "  max_compute_workgroup_size {}x{}x{}, invocations {}",
            l.max_compute_workgroup_size_x,
            l.max_compute_workgroup_size_y,
            l.max_compute_workgroup_size_z,
            l.max_compute_invocations_per_workgroup
        );
        println!(
            "  max_compute_workgroups_per_dimension {}",
            l.max_compute_workgroups_per_dimension
        );
        println!("  max_texture_dimension_2d {}", l.max_texture_dimension_2d);
        println!("  features {:?}", a.features);
    }
    Ok(())
}

fn merge(parts: &[PathBuf], output: &Path, stats: Option<&Path>) -> anyhow::Result<()> {
    let loaded = parts
        .iter()
        .map(|p| prism::render::checkpoint::Checkpoint::load(p))
        .collect::<prism::Result<Vec<_>>>()?;
    let merged = prism::render::merge::merge(&loaded, parts)?;
    for gap in &merged.gaps {
        eprintln!("warning: {gap}");
    }
    let acc = &merged.accumulation;
    prism::output::write_image(output, acc.width, acc.height, &acc.mean())?;
    eprintln!(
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
    let prepared = Prepared::new(prism::scene::load(args.scene)?);
    let gpu = open_gpu(args.gpu_options)?;
    let mut base = RenderOptions::from_scene(&prepared.scene);
    base.width = args.width.unwrap_or(base.width);
    base.height = args.height.unwrap_or(base.height);
    std::fs::create_dir_all(args.out).map_err(|e| Error::Io {
        path: args.out.to_path_buf(),
        source: e,
    })?;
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
            eprintln!(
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
            prism::output::write_image(
                &args.out.join("reference.exr"),
                base.width,
                base.height,
                &pixels,
            )?;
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
            eprintln!(
                "{:>9} {:>5} spp  {:>8.3} s  RMSE {:.5}  estimated {:.5}",
                r.sampler, r.spp, r.seconds, r.rmse, r.estimated_rmse
            );
        },
    )?;
    prism::converge::write_csv(&args.out.join("convergence.csv"), &rows)?;
    let title = format!(
        "{}: error against time ({}x{})",
        args.scene.display(),
        base.width,
        base.height
    );
    prism::converge::plot(&args.out.join("convergence.png"), &rows, &title)?;
    println!("| sampler | spp | seconds | RMSE | estimated RMSE | efficiency 1/(MSE·s) |");
    println!("|---|---:|---:|---:|---:|---:|");
    for r in rows.iter().filter(|r| [1, 4, 16, 64, 256].contains(&r.spp)) {
        println!(
            "| {} | {} | {:.3} | {:.5} | {:.5} | {:.3e} |",
            r.sampler, r.spp, r.seconds, r.rmse, r.estimated_rmse, r.efficiency
        );
    }
    eprintln!(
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
    let input = prism::metrics::load_pair(a, b)?;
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
    println!(
        "{name} {value:.6}{unit} ({}x{}, {} values)",
        input.width, input.height, input.space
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
    println!("| scene | shader | WGSL bytes | compile s | render s ({size}², {spp} spp) |");
    println!("|---|---|---:|---:|---:|");
    for r in &rows {
        println!(
            "| {} | {} | {} | {:.3} | {:.3} |",
            r.scene, r.shader, r.wgsl_bytes, r.compile_seconds, r.render_seconds
        );
    }
    for pair in rows.chunks(2) {
        if let [s, f] = pair {
            println!(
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
    adaptive_threshold: Option<f32>,
    filter: Option<prism::scene::FilterKind>,
    max_depth: Option<u32>,
    aov: &'a [String],
    target_error: Option<f32>,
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
    let mut scene = prism::scene::load(args.scene_path)?;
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
    // Ctrl-C finishes the current pass, then saves the checkpoint and the image.
    let interrupt = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = interrupt.clone();
    ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    options.interrupt = Some(interrupt);
    options.target_error = args.target_error;
    options.time_limit = args.time_limit;
    if args
        .target_error
        .is_some_and(|e| !(e > 0.0 && e.is_finite()))
    {
        return Err(Error::Usage("--target-error must be a positive number".into()).into());
    }
    if args.time_limit.is_some_and(|t| !(t > 0.0 && t.is_finite())) {
        return Err(
            Error::Usage("--time-limit must be a positive number of seconds".into()).into(),
        );
    }
    if let Some(t) = args.adaptive_threshold.or(args.target_error) {
        if !(t > 0.0 && t.is_finite()) {
            return Err(
                Error::Usage("--adaptive-threshold must be a positive number".into()).into(),
            );
        }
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
    let spp_image = match args.aov {
        [] => None,
        [kind, file] if kind == "spp" => Some(PathBuf::from(file)),
        [kind, _] => {
            return Err(Error::Usage(format!("--aov: unknown kind {kind:?}: expected spp")).into());
        }
        _ => return Err(Error::Usage("--aov takes a kind and a file".into()).into()),
    };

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
            Some(path) => image.checkpoint(options.key(&prepared.scene)).save(path)?,
            None => prism::output::write_image(
                output.as_path(),
                image.width,
                image.height,
                &image.mean(),
            )?,
        }
        if let Some(path) = &spp_frame {
            // Sample count per pixel, scaled so the render's maximum spp is white.
            let scale = 1.0 / options.spp as f32;
            // Stored linearly so the PNG's sRGB value is proportional to the count.
            let counts: Vec<[f32; 3]> = image
                .sum
                .iter()
                .map(|s| [prism::output::srgb_to_linear(s[3] * scale); 3])
                .collect();
            prism::output::write_image(path, image.width, image.height, &counts)?;
        }
        let rays = image.rays.total();
        let mrays = rays as f64 / image.seconds.max(1e-9) / 1e6;
        eprintln!(
            "{}x{}, {} spp, {:.3} s, {:.2} Mrays/s ({} rays), setup {:.3} s, {}",
            image.width,
            image.height,
            options.spp,
            image.seconds,
            mrays,
            rays,
            setup_seconds,
            gpu.adapter_name()
        );
        eprintln!(
            "estimated RMSE {:.5}, mean {:.1} spp; stopped: {}",
            image.estimated_rmse,
            image.mean_spp(),
            image.stopped_by.describe()
        );
        if image.stopped_by == prism::render::StopReason::Interrupted {
            eprintln!(
                "interrupted after {} samples per pixel; image written{}",
                image.samples_done,
                if options.checkpoint.is_some() {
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
            eprintln!(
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
        if image.stopped_by == prism::render::StopReason::Interrupted {
            return Err(Interrupted.into());
        }
    }
    Ok(())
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

/// The render was stopped by Ctrl-C after saving its work: exit status 130, as shells do.
#[derive(Debug)]
struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted")
    }
}

impl std::error::Error for Interrupted {}
