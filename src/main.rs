//! The `prism` command line: argument parsing and reporting only; the work is in the library.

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
        /// Pixel sampler: center, grid, random, jittered, poisson or adaptive.
        #[arg(long)]
        sampler: Option<prism::scene::SamplerKind>,
        /// Reconstruction filter: box, tent or gaussian.
        #[arg(long)]
        filter: Option<prism::scene::FilterKind>,
        /// Reflection/refraction bounces (0: no secondary rays).
        #[arg(long)]
        max_depth: Option<u32>,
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
    /// Benchmarks: specialised vs full shader (compile and render time).
    Bench {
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
        Command::Bench {
            scenes,
            size,
            spp,
            repeats,
            json,
        } => bench(
            &scenes,
            &gpu_options,
            size,
            spp,
            repeats.max(1),
            json.as_deref(),
        ),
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
            filter,
            max_depth,
            aov,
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
                filter,
                max_depth,
                aov: &aov,
            };
            render(&args, &gpu_options)
        }
    }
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
        let text = serde_json::to_string_pretty(&rows).context("encoding bench rows")?;
        prism::output::write_atomically(path, |tmp| {
            std::fs::write(tmp, &text).map_err(|e| Error::Io {
                path: tmp.to_path_buf(),
                source: e,
            })
        })?;
    }
    Ok(())
}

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
    filter: Option<prism::scene::FilterKind>,
    max_depth: Option<u32>,
    aov: &'a [String],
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
    let scene = prism::scene::load(args.scene_path)?;
    let prepared = Prepared::new(scene);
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
    options.validate()?;
    let spp_image = match args.aov {
        [] => None,
        [kind, file] if kind == "spp" => Some(PathBuf::from(file)),
        [kind, _] => {
            return Err(Error::Usage(format!("--aov: unknown kind {kind:?}: expected spp")).into());
        }
        _ => return Err(Error::Usage("--aov takes a kind and a file".into()).into()),
    };

    let gpu = Gpu::new(gpu_options)?;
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
    prepared.render(
        &gpu,
        &RenderOptions {
            width: 1,
            height: 1,
            spp: 1,
            ..options.clone()
        },
        &mut |_, _| {},
    )?;
    let setup_seconds = setup_start.elapsed().as_secs_f64();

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

    prism::output::write_image(args.output, image.width, image.height, &image.mean())?;
    if let Some(path) = &spp_image {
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
    if image.rays.nan_samples > 0 {
        eprintln!(
            "warning: {} samples were NaN/Inf and left out of the image",
            image.rays.nan_samples
        );
    }
    if let Some(path) = args.stats {
        let stats = serde_json::json!({
            "scene": args.scene_path,
            "output": args.output,
            "width": image.width,
            "height": image.height,
            "spp": options.spp,
            "sampler": options.sampler.name(),
            "filter": options.filter.name(),
            "mean_spp": image.sum.iter().map(|s| s[3] as f64).sum::<f64>() / image.sum.len() as f64,
            "seed": options.seed,
            "seconds": image.seconds,
            "setup_seconds": setup_seconds,
            "bvh_build_seconds": prepared.gpu.bvh_stats.build_seconds,
            "rays": rays,
            "rays_by_kind": image.rays,
            "mrays_per_s": mrays,
            "nan_samples": image.rays.nan_samples,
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
        let text = serde_json::to_string_pretty(&stats).context("encoding stats")?;
        prism::output::write_atomically(path, |tmp| {
            std::fs::write(tmp, &text).map_err(|e| Error::Io {
                path: tmp.to_path_buf(),
                source: e,
            })
        })?;
    }
    Ok(())
}
