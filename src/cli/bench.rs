//! `prism bench`: arguments, tables and JSON. The measuring is in the library
//! (`prism::bench`).

use super::{progress, write_json};
use prism::bench::{bigmesh, setup, suite, trace};
use prism::render::{Gpu, GpuOptions};
use prism::{report, say};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// The scenes of scenes/bench/ (and the generated 1M-triangle mesh) at a fixed size
    /// and spp: Mrays/s overall and per ray kind, BVH build, pipeline creation, memory.
    Suite(SuiteArgs),
    /// The documented camera's 2^20 rays (and shadow and bounce rays from its hits)
    /// through the trace API against the bunny and the 1M-triangle mesh.
    Trace(TraceArgs),
    /// Specialised vs full shader: compile and render time.
    Specialisation(SpecialisationArgs),
    /// Time to the first pixel per scene, cold (no shader or pipeline cache) and warm.
    Setup(SetupArgs),
}

/// Runs `what`, the suite when none is named.
pub fn run(what: Option<BenchCommand>, gpu_options: &GpuOptions) -> anyhow::Result<()> {
    match what {
        None => suite(gpu_options, &SuiteArgs::default()),
        Some(BenchCommand::Suite(args)) => suite(gpu_options, &args),
        Some(BenchCommand::Trace(args)) => trace(gpu_options, &args),
        Some(BenchCommand::Specialisation(args)) => specialisation(gpu_options, &args),
        Some(BenchCommand::Setup(args)) => setup(&args),
    }
}

/// What the scene benchmarks render and how often, and where the rows go.
#[derive(clap::Args, Clone)]
pub struct RenderRuns {
    /// Image side, pixels.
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
}

#[derive(clap::Args, Clone)]
pub struct SuiteArgs {
    /// Scenes to render (the generated 1M-triangle mesh is made first when missing).
    #[arg(default_values = suite::SCENES)]
    scenes: Vec<PathBuf>,
    #[command(flatten)]
    runs: RenderRuns,
}

impl Default for SuiteArgs {
    fn default() -> SuiteArgs {
        SuiteArgs {
            scenes: suite::SCENES.iter().map(PathBuf::from).collect(),
            runs: RenderRuns {
                size: 256,
                spp: 4,
                repeats: 3,
                json: None,
            },
        }
    }
}

#[derive(clap::Args, Clone)]
pub struct SpecialisationArgs {
    /// Scenes to measure.
    #[arg(default_values = ["scenes/minimal.toml", "scenes/showcase.toml"])]
    scenes: Vec<PathBuf>,
    #[command(flatten)]
    runs: RenderRuns,
}

#[derive(clap::Args, Clone)]
pub struct SetupArgs {
    /// Scenes to measure (every scenes/*.toml when none are named).
    scenes: Vec<PathBuf>,
    /// Cold and warm runs per scene, alternated (the median is reported).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Write the rows as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(clap::Args, Clone)]
pub struct TraceArgs {
    /// Meshes as NAME=FILE.obj.
    #[arg(long = "mesh", default_values = ["bunny=scenes/assets/bunny.obj", "bigmesh=scenes/bench/generated/bigmesh.obj"])]
    meshes: Vec<String>,
    /// Camera image side: 1024 gives 2^20 camera rays.
    #[arg(long, default_value_t = 1024)]
    size: u32,
    /// Timed calls per ray set (after one untimed call; the median is reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Trace-kernel workgroup sizes to compare, interleaved in one run.
    #[arg(long, value_delimiter = ',', default_values_t = [64])]
    workgroups: Vec<u32>,
    /// Trees to compare, interleaved in one run: binary, wide.
    #[arg(long, value_delimiter = ',', default_values = ["binary", "wide"])]
    bvh: Vec<prism::scene::BvhKind>,
    /// Write the shadow and bounce rays (NAME_SET.rays) here for the peer scripts.
    #[arg(long)]
    dump_rays: Option<PathBuf>,
    /// Write the report as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// A fresh device without the disk pipeline cache, so pipeline creation is measured.
fn bench_gpu(gpu_options: &GpuOptions) -> prism::Result<Gpu> {
    Gpu::new(&GpuOptions {
        cache_dir: None,
        ..gpu_options.clone()
    })
}

fn ensure_bigmesh_for(paths: &[&Path]) -> prism::Result<()> {
    let needed = paths.iter().any(|p| {
        p.ends_with("bigmesh.toml") || p.ends_with(Path::new(suite::BIGMESH).file_name().unwrap())
    });
    if needed && !Path::new(suite::BIGMESH).is_file() {
        report!(
            "generating {} ({} triangles)",
            suite::BIGMESH,
            bigmesh::TRIANGLES
        );
        let bar = progress::bar("generating");
        bigmesh::ensure(Path::new(suite::BIGMESH), &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        })?;
        bar.finish_and_clear();
    }
    Ok(())
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.2}"))
}

pub fn suite(gpu_options: &GpuOptions, args: &SuiteArgs) -> anyhow::Result<()> {
    let paths: Vec<&Path> = args.scenes.iter().map(PathBuf::as_path).collect();
    ensure_bigmesh_for(&paths)?;
    let gpu = bench_gpu(gpu_options)?;
    let bar = progress::bar("bench");
    let rows = suite::run(
        &gpu,
        &paths,
        args.runs.size,
        args.runs.spp,
        args.runs.repeats.max(1),
        &mut progress::follow_steps(&bar),
    )?;
    bar.finish_and_clear();
    say!(
        "{}² pixels, {} spp (jittered), median of {}; adapter {}",
        args.runs.size,
        args.runs.spp,
        args.runs.repeats.max(1),
        gpu.adapter_name()
    );
    say!(
        "| scene | triangles | BVH build s | SAH cost | pipeline s | render s | Mrays/s | camera | shadow | secondary | rays c/s/2nd | GPU scene MB | B/triangle | peak host MB |"
    );
    say!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|");
    for r in &rows {
        say!(
            "| {} | {} | {:.3} | {:.1} | {:.2} | {:.3} | {:.2} | {} | {} | {} | {}/{}/{} | {:.1} | {} | {} |",
            r.scene,
            r.triangles,
            r.bvh_build_seconds,
            r.sah_cost,
            r.pipeline_seconds,
            r.render_seconds,
            r.mrays_per_s,
            opt(r.camera_mrays_per_s),
            opt(r.shadow_mrays_per_s),
            opt(r.secondary_mrays_per_s),
            r.rays.camera,
            r.rays.shadow,
            r.rays.secondary,
            r.gpu_scene_bytes as f64 / 1e6,
            r.bytes_per_triangle
                .map_or("–".into(), |b| format!("{b:.0}")),
            r.peak_host_bytes
                .map_or("–".into(), |b| format!("{:.0}", b as f64 / 1e6)),
        );
    }
    if let Some(path) = &args.runs.json {
        write_json(path, &rows)?;
    }
    Ok(())
}

pub fn trace(gpu_options: &GpuOptions, args: &TraceArgs) -> anyhow::Result<()> {
    let meshes = args
        .meshes
        .iter()
        .map(|m| match m.split_once('=') {
            Some((name, path)) if !name.is_empty() && !path.is_empty() => Ok(trace::TraceMesh {
                name: name.into(),
                path: path.into(),
            }),
            _ => Err(prism::Error::Usage(format!(
                "--mesh {m:?}: expected NAME=FILE.obj"
            ))),
        })
        .collect::<prism::Result<Vec<_>>>()?;
    let paths: Vec<&Path> = meshes.iter().map(|m| m.path.as_path()).collect();
    ensure_bigmesh_for(&paths)?;
    let gpu = bench_gpu(gpu_options)?;
    let bar = progress::bar("bench");
    let plan = trace::TracePlan {
        size: args.size,
        repeats: args.repeats.max(1),
        workgroup_sizes: &args.workgroups,
        bvh_kinds: &args.bvh,
        dump: args.dump_rays.as_deref(),
    };
    let report = trace::run(&gpu, &meshes, &plan, &mut progress::follow_steps(&bar))?;
    bar.finish_and_clear();
    say!("adapter {}, median of {}", report.adapter, report.repeats);
    say!(
        "| mesh | bvh | triangles | BVH build s | SAH cost | nodes | depth | GPU scene MB | B/triangle |"
    );
    say!("|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for m in &report.meshes {
        say!(
            "| {} | {} | {} | {:.3} | {:.1} | {} | {} | {:.1} | {:.1} |",
            m.mesh,
            m.bvh,
            m.triangles,
            m.bvh_build_seconds,
            m.sah_cost,
            m.bvh_nodes,
            m.bvh_depth,
            m.gpu_scene_bytes as f64 / 1e6,
            m.bytes_per_triangle
        );
    }
    say!();
    say!("| mesh | bvh | rays | query | workgroup | rays | s | Mrays/s | hits | sum t |");
    say!("|---|---|---|---|---:|---:|---:|---:|---:|---:|");
    for r in &report.rows {
        say!(
            "| {} | {} | {} | {} | {} | {} | {:.4} | {:.2} | {} | {:.2} |",
            r.mesh,
            r.bvh,
            r.rays,
            r.query,
            r.workgroup_size,
            r.ray_count,
            r.seconds,
            r.mrays_per_s,
            r.hits,
            r.sum_t
        );
    }
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}

fn specialisation(gpu_options: &GpuOptions, args: &SpecialisationArgs) -> anyhow::Result<()> {
    let (size, spp) = (args.runs.size, args.runs.spp);
    let paths: Vec<&Path> = args.scenes.iter().map(PathBuf::as_path).collect();
    let bar = progress::bar("bench");
    let rows = prism::bench::specialisation(
        &paths,
        gpu_options,
        size,
        spp,
        args.runs.repeats.max(1),
        &mut progress::follow_steps(&bar),
    )?;
    bar.finish_and_clear();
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
    if let Some(path) = &args.runs.json {
        write_json(path, &rows)?;
    }
    Ok(())
}

fn setup(args: &SetupArgs) -> anyhow::Result<()> {
    let scenes = if args.scenes.is_empty() {
        setup::default_scenes(Path::new("scenes"))?
    } else {
        args.scenes.clone()
    };
    let paths: Vec<&Path> = scenes.iter().map(PathBuf::as_path).collect();
    let exe = std::env::current_exe()?;
    let bar = progress::bar("bench");
    let rows = setup::setup(
        &exe,
        &paths,
        args.repeats.max(1),
        &mut progress::follow_steps(&bar),
    )?;
    bar.finish_and_clear();
    say!("| scene | cold setup s | warm setup s | cold process s | warm process s |");
    say!("|---|---:|---:|---:|---:|");
    for r in &rows {
        say!(
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} |",
            r.scene,
            r.cold_seconds,
            r.warm_seconds,
            r.cold_process_seconds,
            r.warm_process_seconds
        );
    }
    if let Some(path) = &args.json {
        write_json(path, &rows)?;
    }
    Ok(())
}
