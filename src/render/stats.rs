//! What `prism render --stats` and `prism merge --stats` write: a render's settings, what
//! it took and what it found, as JSON for scripts (bench/, tools/) to read; and what
//! `prism render --dry-run` prints. The keys are the field names.

use super::checkpoint::Checkpoint;
use super::counts::RayCounts;
use super::dispatch::DispatchReport;
use super::merge::Merged;
use super::progressive::{Accumulation, RenderOptions, StopReason};
use crate::Prepared;
use std::path::{Path, PathBuf};

/// This run's share of a render: one resumed from a checkpoint counts the runs before it
/// in its totals (`Accumulation::seconds` and `rays`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThisRun {
    pub seconds: f64,
    pub rays: u64,
    /// Seconds of the runs before the resume; 0 for a render that did not resume.
    pub earlier_seconds: f64,
}

impl ThisRun {
    /// `image`'s run, after the runs saved in `resumed`.
    pub fn new(image: &Accumulation, resumed: Option<&Checkpoint>) -> ThisRun {
        let (earlier_seconds, earlier_rays) =
            resumed.map_or((0.0, 0), |c| (c.seconds, c.rays.total()));
        ThisRun {
            seconds: image.seconds - earlier_seconds,
            rays: image.rays.total() - earlier_rays,
            earlier_seconds,
        }
    }

    /// Millions of rays per second.
    pub fn mrays_per_s(&self) -> f64 {
        self.rays as f64 / self.seconds.max(1e-9) / 1e6
    }
}

/// `prism render --dry-run`: what a render would do, from the scene and options alone
/// (nothing rendered, no device opened).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RenderPlan {
    pub scene: PathBuf,
    /// The file it would write: the `--partial` when there is one, else the image.
    pub output: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Samples per pixel: the cap under a stop rule.
    pub spp: u32,
    /// The sample indices it would take, `[first, end)`.
    pub samples: [u32; 2],
    /// A `--tile-region` shard's pixels: x, y, width, height.
    pub region: Option<[u32; 4]>,
    pub sampler: &'static str,
    pub filter: &'static str,
    pub seed: u32,
    pub max_depth: u32,
    pub target_error: Option<f32>,
    pub time_limit: Option<f64>,
    /// The `--frames` range `[first, end)`, and the frames the scene has.
    pub frames: Option<[u32; 2]>,
    pub scene_frames: u32,
    pub triangles: usize,
    pub features: Vec<&'static str>,
}

impl RenderPlan {
    pub fn new(
        prepared: &Prepared,
        options: &RenderOptions,
        scene: &Path,
        output: &Path,
        frames: Option<std::ops::Range<u32>>,
    ) -> RenderPlan {
        let s = &options.settings;
        RenderPlan {
            scene: scene.to_path_buf(),
            output: output.to_path_buf(),
            width: s.width,
            height: s.height,
            spp: s.spp,
            samples: [options.first_sample, options.sample_end.unwrap_or(s.spp)],
            region: options.region,
            sampler: s.sampler.name(),
            filter: s.filter.name(),
            seed: s.seed,
            max_depth: s.max_depth,
            target_error: options.target_error,
            time_limit: options.time_limit,
            frames: frames.map(|r| [r.start, r.end]),
            scene_frames: prepared.scene.animation.as_ref().map_or(1, |a| a.frames),
            triangles: prepared.scene.triangle_count(),
            features: prepared.gpu.features.names(),
        }
    }
}

/// `prism render --stats`: one render, or one frame of `--frames`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RenderStats {
    pub scene: PathBuf,
    /// The image file (`-o`), named also when a `--partial` was written instead.
    pub output: PathBuf,
    /// The whole image's size, also for a `--tile-region` shard.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel asked for: the most a pixel gets under a stop rule or adaptive.
    pub spp: u32,
    pub sampler: &'static str,
    pub filter: &'static str,
    /// "whitted" or "path".
    pub integrator: &'static str,
    /// The seed of this render (of this frame, with `--frames`).
    pub seed: u32,
    /// Reflection/refraction bounces.
    pub max_depth: u32,
    /// Samples taken per pixel, averaged over the pixels held.
    pub mean_spp: f64,
    /// The samples' own estimate of the image's RMSE; null while no pixel can tell.
    pub estimated_rmse: f64,
    pub stopped_by: StopReason,
    /// Seconds from the first dispatch to the readback, the runs before a resume included.
    pub seconds: f64,
    /// Seconds before rendering: parsing, the BVH, the pipeline and its first dispatch.
    pub setup_seconds: f64,
    pub dispatches: u32,
    /// How the work was cut into dispatches: budget, longest, workgroup, tile, timing.
    pub dispatch: DispatchReport,
    /// Rays this run traced (a resumed render's earlier runs left out).
    pub rays: u64,
    /// The counters, the runs before a resume included.
    #[serde(serialize_with = "counts_with_f64_weights")]
    pub rays_by_kind: RayCounts,
    /// This run's rays per pixel of the whole image.
    pub rays_per_pixel: f64,
    /// This run's millions of rays per second.
    pub mrays_per_s: f64,
    /// Samples that came out NaN/Inf and were left out of the image.
    pub nan_samples: u64,
    /// The first pixel (x, y) with such a sample in this run.
    pub first_nan_pixel: Option<[u32; 2]>,
    /// Secondary rays left out for their weight, and dropped from a full ray stack.
    pub pruned_branches: u64,
    pub dropped_branches: u64,
    /// "name (backend, driver)".
    pub adapter: String,
    pub triangles: usize,
    /// Triangles the loader left out (zero area or non-finite vertices).
    pub dropped_triangles: usize,
    /// What a ray is tested against at the top level ([`crate::gpu::GpuScene::primitive_count`]).
    pub primitives: usize,
    pub bvh_nodes: usize,
    pub bvh_depth: u32,
    pub sah_cost: f64,
    pub bvh_build_seconds: f64,
    pub gpu_scene_bytes: usize,
    /// The scene's features, and those the render's shader was built for.
    pub features: Vec<&'static str>,
    pub shader_features: Vec<&'static str>,
}

impl RenderStats {
    /// The stats of `image`, rendered from `prepared` (loaded from `scene`) with `options`
    /// on `adapter`, after `setup_seconds` of setup, for the image file `output`.
    pub fn new(
        prepared: &Prepared,
        options: &RenderOptions,
        image: &Accumulation,
        scene: &Path,
        output: &Path,
        setup_seconds: f64,
        adapter: String,
    ) -> RenderStats {
        let run = ThisRun::new(image, options.resume.as_deref());
        let bvh = &prepared.gpu.bvh_stats;
        RenderStats {
            scene: scene.to_path_buf(),
            output: output.to_path_buf(),
            width: image.width,
            height: image.height,
            spp: options.settings.spp,
            sampler: options.settings.sampler.name(),
            filter: options.settings.filter.name(),
            integrator: options.settings.integrator.name(),
            seed: options.settings.seed,
            max_depth: options.settings.max_depth,
            mean_spp: image.mean_spp(),
            estimated_rmse: image.estimated_rmse,
            stopped_by: image.stopped_by,
            seconds: image.seconds,
            setup_seconds,
            dispatches: image.dispatches,
            dispatch: image.dispatch.clone(),
            rays: run.rays,
            rays_by_kind: image.rays,
            rays_per_pixel: run.rays as f64 / (image.width as f64 * image.height as f64),
            mrays_per_s: run.mrays_per_s(),
            nan_samples: image.rays.nan_samples,
            first_nan_pixel: image.rays.first_nan_pixel,
            pruned_branches: image.rays.pruned_branches,
            dropped_branches: image.rays.dropped_branches,
            adapter,
            triangles: prepared.scene.triangle_count(),
            dropped_triangles: prepared.scene.dropped_triangles,
            primitives: prepared.gpu.primitive_count(),
            bvh_nodes: bvh.nodes,
            bvh_depth: bvh.depth,
            sah_cost: bvh.sah_cost,
            bvh_build_seconds: bvh.build_seconds,
            gpu_scene_bytes: prepared.gpu.buffer_bytes(),
            features: prepared.gpu.features.names(),
            shader_features: options.shader_features(&prepared.gpu).names(),
        }
    }
}

/// `prism merge --stats`: the partials merged and the accumulation they make.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MergeStats {
    pub partials: Vec<PathBuf>,
    pub width: u32,
    pub height: u32,
    /// The sample range the merge is complete for, `0..samples`.
    pub samples: u32,
    pub rays: u64,
    #[serde(serialize_with = "counts_with_f64_weights")]
    pub rays_by_kind: RayCounts,
    /// The partials' render seconds, summed.
    pub seconds: f64,
    pub estimated_rmse: f64,
    /// One line per kind of pixel whose samples are incomplete.
    pub gaps: Vec<String>,
}

impl MergeStats {
    pub fn new(merged: &Merged, partials: &[PathBuf]) -> MergeStats {
        let acc = &merged.accumulation;
        MergeStats {
            partials: partials.to_vec(),
            width: acc.width,
            height: acc.height,
            samples: merged.samples,
            rays: acc.rays.total(),
            rays_by_kind: acc.rays,
            seconds: acc.seconds,
            estimated_rmse: acc.estimated_rmse,
            gaps: merged.gaps.clone(),
        }
    }
}

/// The counters with their f32 weights written as the f64 they widen to, so a reader holding
/// numbers in f64 (Python, jq) gets the renderer's value exactly (the shortest f32 text,
/// 0.8, reads back as another number); keys in alphabetical order.
fn counts_with_f64_weights<S: serde::Serializer>(
    counts: &RayCounts,
    to: S,
) -> Result<S::Ok, S::Error> {
    use serde::Serialize;
    serde_json::to_value(counts)
        .map_err(serde::ser::Error::custom)?
        .serialize(to)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::merge::merge;
    use crate::render::progressive::StopReason;
    use serde_json::{Value, json};

    /// A 4×2 image of the scene below, 3 samples per pixel, resumed from `earlier`.
    fn accumulation(earlier: &Checkpoint) -> Accumulation {
        Accumulation {
            width: 4,
            height: 2,
            sum: vec![[0.5, 0.5, 0.5, 3.0]; 8],
            sum_sq: vec![[0.1, 0.1, 0.1, 3.0]; 8],
            sum_odd: vec![[0.2, 0.2, 0.2, 1.0]; 8],
            layers: Default::default(),
            sequence: true,
            rays: RayCounts {
                camera: 24,
                shadow: 40,
                secondary: 8,
                nan_samples: 1,
                pruned_branches: 2,
                dropped_branches: 0,
                max_branch_weight: 0.8,
                max_weight_sum: 1.5,
                first_nan_pixel: Some([3, 1]),
            },
            seconds: earlier.seconds + 2.0,
            dispatches: 5,
            estimated_rmse: f64::NAN,
            stopped_by: StopReason::SamplesDone,
            passes: 2,
            spp: 3,
            sample_begin: 0,
            samples_done: 3,
            region: [0, 0, 4, 2],
            longest_pass_seconds: 1.0,
            dispatch: Default::default(),
            checkpoint_error: None,
            identity: earlier.identity.clone(),
        }
    }

    fn checkpoint(seconds: f64, camera_rays: u64) -> Checkpoint {
        Checkpoint {
            identity: crate::render::checkpoint::RenderIdentity {
                key: 1,
                scene_key: 2,
                settings: String::new(),
            },
            width: 4,
            height: 2,
            sample_begin: 0,
            samples_done: 1,
            region: [0, 0, 4, 2],
            spp: 3,
            seconds,
            rays: RayCounts {
                camera: camera_rays,
                max_branch_weight: 0.8,
                ..Default::default()
            },
            sum: vec![[0.1, 0.2, 0.3, 1.0]; 8],
            sum_sq: vec![[0.01, 0.04, 0.09, 1.0]; 8],
            sum_odd: vec![[0.0; 4]; 8],
            sequence: true,
        }
    }

    /// The 34 keys `--stats` has always written, and values worked out by hand: this run's
    /// share after a resume, the f32 weights as f64, NaN as null.
    #[test]
    fn render_stats_keys_and_values() {
        let scene = crate::scene::parse_str(
            "[camera]\nwidth = 4\nheight = 2\n[[objects]]\ntype = \"sphere\"\n\
             [[objects]]\ntype = \"plane\"\n",
            Path::new("s.toml"),
            Path::new("."),
        )
        .unwrap();
        let prepared = Prepared::new(scene);
        let mut options = RenderOptions::from_scene(&prepared.scene);
        options.settings.spp = 3;
        let earlier = checkpoint(1.0, 8);
        options.resume = Some(std::sync::Arc::new(earlier.clone()));
        let image = accumulation(&earlier);
        let stats = RenderStats::new(
            &prepared,
            &options,
            &image,
            Path::new("s.toml"),
            Path::new("out.png"),
            0.25,
            "lavapipe (Vulkan, Mesa)".into(),
        );
        let value = serde_json::to_value(&stats).unwrap();
        let keys = sorted_keys(&value);
        assert_eq!(
            keys,
            [
                "adapter",
                "bvh_build_seconds",
                "bvh_depth",
                "bvh_nodes",
                "dispatch",
                "dispatches",
                "dropped_branches",
                "dropped_triangles",
                "estimated_rmse",
                "features",
                "filter",
                "first_nan_pixel",
                "gpu_scene_bytes",
                "height",
                "integrator",
                "max_depth",
                "mean_spp",
                "mrays_per_s",
                "nan_samples",
                "output",
                "primitives",
                "pruned_branches",
                "rays",
                "rays_by_kind",
                "rays_per_pixel",
                "sah_cost",
                "sampler",
                "scene",
                "seconds",
                "seed",
                "setup_seconds",
                "shader_features",
                "spp",
                "stopped_by",
                "triangles",
                "width",
            ]
        );
        // This run: 72 rays less the checkpoint's 8, in 3 − 1 seconds.
        assert_eq!(value["rays"], 64);
        assert_eq!(value["seconds"], 3.0);
        assert_eq!(value["mrays_per_s"], 64.0 / 2.0 / 1e6);
        assert_eq!(value["rays_per_pixel"], 64.0 / 8.0);
        assert_eq!(value["rays_by_kind"]["camera"], 24);
        assert_eq!(value["rays_by_kind"]["max_branch_weight"], 0.8f32 as f64);
        assert!(value["rays_by_kind"].get("first_nan_pixel").is_none());
        assert_eq!(value["first_nan_pixel"], json!([3, 1]));
        assert_eq!(value["estimated_rmse"], Value::Null);
        assert_eq!(value["stopped_by"], "samples_done");
        assert_eq!(value["mean_spp"], 3.0);
        assert_eq!(value["sampler"], "sobol");
        assert_eq!(value["output"], "out.png");
        // The sphere in the BVH, the plane outside it.
        assert_eq!(value["primitives"], 2);
        let text = serde_json::to_string(&stats).unwrap();
        assert!(
            text.contains("\"max_branch_weight\":0.800000011920929"),
            "{text}"
        );
    }

    /// The keys `merge --stats` has always written; one partial of 1 of 3 samples leaves a gap.
    /// The keys of a JSON object, sorted.
    fn sorted_keys(value: &Value) -> Vec<&str> {
        let Value::Object(map) = value else {
            panic!("not an object: {value}")
        };
        let mut keys: Vec<&str> = map.keys().map(String::as_str).collect();
        keys.sort_unstable();
        keys
    }

    #[test]
    fn merge_stats_keys_and_values() {
        let parts = [checkpoint(1.5, 8)];
        let names = [PathBuf::from("a.prism")];
        let stats = MergeStats::new(&merge(&parts, &names).unwrap(), &names);
        let value = serde_json::to_value(&stats).unwrap();
        let keys = sorted_keys(&value);
        assert_eq!(
            keys,
            [
                "estimated_rmse",
                "gaps",
                "height",
                "partials",
                "rays",
                "rays_by_kind",
                "samples",
                "seconds",
                "width",
            ]
        );
        assert_eq!(value["partials"], json!(["a.prism"]));
        assert_eq!(value["rays"], 8);
        assert_eq!(value["seconds"], 1.5);
        assert_eq!(value["samples"], 3);
        assert_eq!(value["gaps"].as_array().map(Vec::len), Some(1));
        assert_eq!(value["rays_by_kind"]["max_branch_weight"], 0.8f32 as f64);
    }
}
