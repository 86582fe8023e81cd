//! `prism bench`: figures that live in benchmarks, never in timed unit tests. Each figure
//! is measured side by side in one run (variants interleaved, median of the repeats) so the
//! ratios hold on noisy machines.

use crate::Prepared;
use crate::error::Result;
use crate::render::{Gpu, GpuOptions, RenderOptions};
use std::path::Path;
use std::time::Instant;

/// How far a benchmark has got, for a progress display: `done` of `total` steps, the
/// next one described.
pub struct BenchStep<'a> {
    pub done: usize,
    pub total: usize,
    pub what: &'a str,
}

/// One row of the specialisation benchmark.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SpecialisationRow {
    pub scene: String,
    pub shader: &'static str,
    pub features: Vec<&'static str>,
    pub wgsl_bytes: usize,
    /// Pipeline creation plus the first (1×1 pixel) dispatch: lavapipe compiles its LLVM
    /// code lazily at the first dispatch, so creation alone would undercount it.
    pub compile_seconds: f64,
    pub render_seconds: f64,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
}

/// The middle value of a benchmark's repeats (the upper of the two middle ones).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Specialised vs full shader: compile and render time for each scene, `repeats` times.
pub fn specialisation(
    scenes: &[&Path],
    gpu_options: &GpuOptions,
    size: u32,
    spp: u32,
    repeats: usize,
    progress: &mut dyn FnMut(BenchStep),
) -> Result<Vec<SpecialisationRow>> {
    let mut rows = Vec::new();
    let total = scenes.len() * repeats * 2;
    let mut done = 0;
    for path in scenes {
        let prepared = Prepared::new(crate::scene::load(path)?);
        let mut options = RenderOptions::from_scene(&prepared.scene);
        options.settings.width = size;
        options.settings.height = size;
        options.settings.spp = spp;
        let mut times = [(Vec::new(), Vec::new()), (Vec::new(), Vec::new())];
        for _ in 0..repeats {
            for (variant, full) in [false, true].into_iter().enumerate() {
                let what = format!(
                    "{} ({})",
                    path.display(),
                    if full { "full" } else { "specialised" }
                );
                progress(BenchStep {
                    done,
                    total,
                    what: &what,
                });
                done += 1;
                // A fresh device has empty pipeline caches: the first render compiles.
                let gpu = Gpu::new(&GpuOptions {
                    cache_dir: None,
                    ..gpu_options.clone()
                })?;
                let tiny = RenderOptions {
                    full_shader: full,
                    ..options.warm_up()
                };
                let start = Instant::now();
                prepared.render(&gpu, &tiny, &mut |_, _| {})?;
                times[variant].0.push(start.elapsed().as_secs_f64());
                let opts = RenderOptions {
                    full_shader: full,
                    ..options.clone()
                };
                let image = prepared.render(&gpu, &opts, &mut |_, _| {})?;
                times[variant].1.push(image.seconds);
            }
        }
        for (variant, full) in [false, true].into_iter().enumerate() {
            let features = if full {
                crate::gpu::Features::full_for(prepared.gpu.features)
            } else {
                prepared.gpu.features
            };
            rows.push(SpecialisationRow {
                scene: path.display().to_string(),
                shader: if full { "full" } else { "specialised" },
                features: features.names(),
                wgsl_bytes: crate::shader::assemble(features, crate::shader::Kernel::Render).len(),
                compile_seconds: median(times[variant].0.clone()),
                render_seconds: median(times[variant].1.clone()),
                width: size,
                height: size,
                spp,
            });
        }
    }
    Ok(rows)
}

pub mod bigmesh;
pub mod rays;
pub mod setup;
pub mod suite;
pub mod trace;
