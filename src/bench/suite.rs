//! `prism bench suite`: whole renders of the benchmark scenes at a fixed size and spp.
//!
//! Per-kind throughput comes from three renders of each scene that differ only in which
//! rays they cast: without lights and bounces (camera rays only), with lights but no
//! bounces (camera + shadow), and the scene as written (all three kinds). Each kind's time
//! is the difference between two of them, so it includes that kind's shading, not just its
//! traversal; the `trace` benchmark measures bare traversal.

use super::{BenchStep, median};
use crate::Prepared;
use crate::error::Result;
use crate::render::{Gpu, RayCounts, RenderOptions};
use crate::scene::{Light, RenderSettings, SamplerKind};
use std::path::Path;
use std::time::Instant;

/// The default scene list: scenes/bench/ and the showcase.
pub const SCENES: [&str; 5] = [
    "scenes/bench/bunny.toml",
    "scenes/bench/teapot.toml",
    "scenes/bench/bigmesh.toml",
    "scenes/showcase.toml",
    "scenes/bench/glass_mirror.toml",
];

/// Where the suite's generated 1M-triangle mesh lives (next to bigmesh.toml).
pub const BIGMESH: &str = "scenes/bench/generated/bigmesh.obj";

#[derive(Debug, Clone, serde::Serialize)]
pub struct SuiteRow {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub triangles: usize,
    pub primitives: usize,
    pub load_seconds: f64,
    pub bvh_build_seconds: f64,
    pub sah_cost: f64,
    /// Pipeline creation plus the first 1×1 dispatch (lavapipe compiles at first use).
    pub pipeline_seconds: f64,
    pub render_seconds: f64,
    pub rays: RayCounts,
    pub mrays_per_s: f64,
    /// Camera, shadow and secondary Mrays/s, each from its share of the render time (see
    /// the module doc); `None` where the difference was not positive (noise).
    pub camera_mrays_per_s: Option<f64>,
    pub shadow_mrays_per_s: Option<f64>,
    pub secondary_mrays_per_s: Option<f64>,
    pub gpu_scene_bytes: usize,
    /// Scene buffer bytes per triangle (`None` without triangles).
    pub bytes_per_triangle: Option<f64>,
    /// The process's peak resident memory so far (VmHWM), bytes; `None` off Linux.
    pub peak_host_bytes: Option<u64>,
}

/// The process's peak resident set size, from /proc/self/status.
pub fn peak_host_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Measures every scene in `paths` at `size`² and `spp` (jittered sampling), `repeats`
/// times per variant, interleaved.
pub fn run(
    gpu: &Gpu,
    paths: &[&Path],
    size: u32,
    spp: u32,
    repeats: usize,
    progress: &mut dyn FnMut(BenchStep),
) -> Result<Vec<SuiteRow>> {
    let mut rows = Vec::new();
    // Per scene: loading and compiling, then each repeat.
    let total = paths.len() * (1 + repeats);
    let mut done = 0;
    for path in paths {
        let name = path.display().to_string();
        progress(BenchStep {
            done,
            total,
            what: &format!("{name}: loading, building, compiling"),
        });
        done += 1;
        let start = Instant::now();
        let scene = crate::scene::load(path)?;
        let load_seconds = start.elapsed().as_secs_f64();
        let prepared = Prepared::new(scene.clone());
        let options = RenderOptions::new(RenderSettings {
            width: size,
            height: size,
            spp,
            sampler: SamplerKind::Jittered,
            ..scene.render.clone()
        });
        let start = Instant::now();
        prepared.render(gpu, &options.warm_up(), &mut |_, _| {})?;
        let pipeline_seconds = start.elapsed().as_secs_f64();

        // The variants: camera rays only; camera + shadow; everything.
        let mut unlit = scene.clone();
        unlit.lights.retain(|l| matches!(l, Light::Ambient { .. }));
        let unlit = Prepared::new(unlit);
        let flat = RenderOptions {
            settings: RenderSettings {
                max_depth: 0,
                ..options.settings.clone()
            },
            ..options.clone()
        };
        let variants = [(&unlit, &flat), (&prepared, &flat), (&prepared, &options)];
        for (p, o) in variants {
            p.render(gpu, &o.warm_up(), &mut |_, _| {})?;
        }
        let mut times = vec![Vec::new(); variants.len()];
        let mut rays = RayCounts::default();
        for repeat in 0..repeats {
            progress(BenchStep {
                done,
                total,
                what: &format!("{name}: repeat {} of {repeats}", repeat + 1),
            });
            done += 1;
            for (k, (p, o)) in variants.iter().enumerate() {
                let image = p.render(gpu, o, &mut |_, _| {})?;
                times[k].push(image.seconds);
                if k == 2 {
                    rays = image.rays;
                }
            }
        }
        let t: Vec<f64> = times.into_iter().map(median).collect();
        let rate = |count: u64, seconds: f64| {
            (seconds > 0.0 && count > 0).then(|| count as f64 / seconds * 1e-6)
        };
        let triangles = scene.triangle_count();
        let bytes = prepared.gpu.buffer_bytes();
        rows.push(SuiteRow {
            scene: path.display().to_string(),
            width: size,
            height: size,
            spp,
            triangles,
            primitives: prepared.gpu.primitive_count(),
            load_seconds,
            bvh_build_seconds: prepared.gpu.bvh_stats.build_seconds,
            sah_cost: prepared.gpu.bvh_stats.sah_cost,
            pipeline_seconds,
            render_seconds: t[2],
            rays,
            mrays_per_s: rays.total() as f64 / t[2] * 1e-6,
            camera_mrays_per_s: rate(rays.camera, t[0]),
            shadow_mrays_per_s: rate(rays.shadow, t[1] - t[0]),
            secondary_mrays_per_s: rate(rays.secondary, t[2] - t[1]),
            gpu_scene_bytes: bytes,
            bytes_per_triangle: (triangles > 0).then(|| bytes as f64 / triangles as f64),
            peak_host_bytes: peak_host_bytes(),
        });
    }
    Ok(rows)
}
