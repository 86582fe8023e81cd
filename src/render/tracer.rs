//! Progressive rendering: bounded dispatches (a tile × a few samples each) add samples to
//! per-pixel running sums; the host reads the sums back at the end.

use super::buffers::{SceneBuffers, entry, read_back, storage};
use super::device::Gpu;
use crate::error::{Error, Result};
use crate::gpu::GpuScene;
use crate::gpu::flatten::{FrameSettings, sampling_features, scene_info};
use crate::gpu::layout::{COUNTER_WORDS, GpuDispatch};
use crate::gpu::{Feature, Features};
use crate::scene::Scene;
use crate::scene::{FilterKind, SamplerKind};
use crate::shader::Kernel;
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Camera samples one dispatch may take (tile pixels × samples), so no single submission
/// runs long enough to trip a GPU watchdog and the progress bar keeps moving.
pub const SAMPLES_PER_DISPATCH: u64 = 1 << 18;

/// What to render. Everything defaults from the scene file.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u32,
    pub sampler: SamplerKind,
    pub filter: FilterKind,
    /// Reflection/refraction bounces; 0 traces only camera and shadow rays.
    pub max_depth: u32,
    /// Branches whose weight falls below this are left out (and counted).
    pub min_weight: f32,
    /// Pending secondary rays kept at once (at most `RAY_STACK_SIZE`, the default).
    pub ray_stack_limit: u32,
    pub adaptive_min_spp: u32,
    pub adaptive_threshold: f32,
    /// Side of the square tiles one dispatch covers.
    pub tile_size: u32,
    /// Use the shader with every feature instead of the scene's specialised one (for
    /// comparison; the image is the same).
    pub full_shader: bool,
}

impl RenderOptions {
    /// The scene's own size, samples and seed.
    pub fn from_scene(scene: &Scene) -> RenderOptions {
        RenderOptions {
            width: scene.camera.width,
            height: scene.camera.height,
            spp: scene.render.spp,
            seed: scene.render.seed,
            sampler: scene.render.sampler,
            max_depth: scene.render.max_depth,
            min_weight: scene.render.min_weight,
            ray_stack_limit: crate::gpu::layout::RAY_STACK_SIZE,
            filter: scene.render.filter,
            adaptive_min_spp: scene.render.adaptive_min_spp,
            adaptive_threshold: scene.render.adaptive_threshold,
            tile_size: 256,
            full_shader: false,
        }
    }
}

impl RenderOptions {
    /// The feature set the render's shader is built for.
    pub fn shader_features(&self, scene: &GpuScene) -> Features {
        if self.full_shader {
            Features::all()
        } else {
            scene
                .features
                .union(sampling_features(self.sampler, self.filter))
        }
    }

    /// The sampling half of the per-render constants.
    pub fn frame(&self) -> FrameSettings {
        FrameSettings {
            width: self.width,
            height: self.height,
            seed: self.seed,
            spp: self.spp,
            sampler: self.sampler,
            filter: self.filter,
            adaptive_min_spp: self.adaptive_min_spp,
            adaptive_threshold: self.adaptive_threshold,
            max_depth: self.max_depth,
            min_weight: self.min_weight,
            ray_stack_limit: self.ray_stack_limit,
        }
    }

    /// Checks that need the sampler: the grid wants a square sample count.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 || self.spp == 0 || self.tile_size == 0 {
            return Err(Error::Usage(
                "width, height, spp and tile size must be at least 1".into(),
            ));
        }
        if self.max_depth > crate::scene::MAX_DEPTH {
            return Err(Error::Usage(format!(
                "max depth must be at most {}",
                crate::scene::MAX_DEPTH
            )));
        }
        if self.sampler == SamplerKind::Grid {
            crate::scene::check_grid_spp(self.spp).map_err(Error::Usage)?;
        }
        Ok(())
    }
}

/// Rays traced, by kind, samples dropped for being NaN/Inf, and the ray-tree bookkeeping.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RayCounts {
    pub camera: u64,
    pub shadow: u64,
    pub secondary: u64,
    pub nan_samples: u64,
    /// Secondary rays left out because their weight fell below `min_weight`.
    pub pruned_branches: u64,
    /// Secondary rays dropped because the pending-ray stack was full (the lightest goes).
    pub dropped_branches: u64,
    /// Largest weight (channel) of any secondary ray.
    pub max_branch_weight: f32,
    /// Largest sum, over one camera ray, of the weights of its tree's leaves.
    pub max_weight_sum: f32,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.secondary
    }
}

/// The accumulated result: per-pixel sums, from which the mean and its variance follow.
#[derive(Debug, Clone)]
pub struct Accumulation {
    pub width: u32,
    pub height: u32,
    /// Per pixel: sum of r, g, b and the sample count.
    pub sum: Vec<[f32; 4]>,
    /// Per pixel: sum of r², g², b² (fourth value unused).
    pub sum_sq: Vec<[f32; 4]>,
    pub rays: RayCounts,
    /// Seconds from the first dispatch to the readback.
    pub seconds: f64,
    pub dispatches: u32,
}

impl Accumulation {
    /// Per-pixel mean radiance (linear RGB); black where no sample survived.
    pub fn mean(&self) -> Vec<[f32; 3]> {
        self.sum
            .iter()
            .map(|s| {
                if s[3] > 0.0 {
                    [s[0] / s[3], s[1] / s[3], s[2] / s[3]]
                } else {
                    [0.0; 3]
                }
            })
            .collect()
    }
}

/// Renders `gpu_scene` and calls `progress(done, total)` after each dispatch completes.
pub fn render(
    gpu: &Gpu,
    scene: &Scene,
    gpu_scene: &GpuScene,
    options: &RenderOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Accumulation> {
    options.validate()?;
    let (w, h) = (options.width, options.height);
    let shader_features = options.shader_features(gpu_scene);
    let pipeline = gpu.pipeline(shader_features, Kernel::Render)?;
    let scene_buffers = SceneBuffers::upload(gpu, gpu_scene, shader_features)?;
    let pixels = w as u64 * h as u64;
    let info = scene_info(scene, gpu_scene, &options.frame());

    let (info_buf, dispatch_buf, sum_buf, sq_buf, counter_buf, bind0) =
        gpu.scoped("allocating the image", || -> Result<_> {
            let info_buf = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("scene info"),
                    contents: bytemuck::bytes_of(&info),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let dispatch_buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("dispatch"),
                size: std::mem::size_of::<GpuDispatch>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let zeros = vec![[0.0f32; 4]; pixels as usize];
            let sum_buf = storage(gpu, "accumulated sum", &zeros, wgpu::BufferUsages::COPY_SRC)?;
            let sq_buf = storage(
                gpu,
                "accumulated squares",
                &zeros,
                wgpu::BufferUsages::COPY_SRC,
            )?;
            let counter_buf = storage(
                gpu,
                "ray counters",
                &[0u32; COUNTER_WORDS],
                wgpu::BufferUsages::COPY_SRC,
            )?;
            // Poisson-disk table: only a shader with that sampler declares the binding.
            let poisson_buf = if shader_features.contains(Feature::SamplerPoisson) {
                let (table, _) = crate::sampling::poisson_disk(options.spp, options.seed as u64);
                Some(storage(
                    gpu,
                    "poisson table",
                    &table,
                    wgpu::BufferUsages::empty(),
                )?)
            } else {
                None
            };
            let mut frame_entries = vec![
                entry(0, &info_buf),
                entry(1, &dispatch_buf),
                entry(2, &sum_buf),
                entry(3, &sq_buf),
                entry(4, &counter_buf),
            ];
            if let Some(p) = &poisson_buf {
                frame_entries.push(entry(8, p));
            }
            let bind0 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("frame"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &frame_entries,
            });
            Ok((info_buf, dispatch_buf, sum_buf, sq_buf, counter_buf, bind0))
        })??;
    let _ = &info_buf;
    let bind1 = gpu.scoped("binding the scene", || {
        scene_buffers.bind_group(gpu, &pipeline, Kernel::Render)
    })?;

    // Samples per dispatch depend only on the tile size, never on where a tile lies, and
    // samples are added in index order, so the image is the same for any split.
    let tile = options.tile_size.min(w.max(h));
    let tile_pixels = tile as u64 * tile as u64;
    let batch = (SAMPLES_PER_DISPATCH / tile_pixels).clamp(1, options.spp as u64) as u32;
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(tile))
        .flat_map(|ty| (0..w.div_ceil(tile)).map(move |tx| (tx * tile, ty * tile)))
        .collect();
    let batches = options.spp.div_ceil(batch);
    let total = batches as u64 * tiles.len() as u64;

    let start = Instant::now();
    let mut done = 0u64;
    let mut previous: Option<wgpu::SubmissionIndex> = None;
    let validation = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    for b in 0..batches {
        let sample_begin = b * batch;
        let sample_count = batch.min(options.spp - sample_begin);
        for &(x, y) in &tiles {
            let params = GpuDispatch {
                tile_origin: [x, y],
                tile_size: [tile.min(w - x), tile.min(h - y)],
                sample_begin,
                sample_count,
                _pad: [0; 2],
            };
            gpu.queue
                .write_buffer(&dispatch_buf, 0, bytemuck::bytes_of(&params));
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bind0, &[]);
                pass.set_bind_group(1, &bind1, &[]);
                pass.dispatch_workgroups(
                    params.tile_size[0].div_ceil(8),
                    params.tile_size[1].div_ceil(8),
                    1,
                );
            }
            let index = gpu.queue.submit([encoder.finish()]);
            // Keep one dispatch queued behind the running one: the GPU never idles and the
            // host knows how far it has got.
            if let Some(prev) = previous.replace(index) {
                gpu.device
                    .poll(wgpu::PollType::Wait {
                        submission_index: Some(prev),
                        timeout: None,
                    })
                    .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
                gpu.check_lost()?;
                done += 1;
                progress(done, total);
            }
        }
    }
    if let Some(e) = pollster::block_on(validation.pop()) {
        return Err(Error::Gpu(format!("rendering: {e}")));
    }
    let sum = read_back(gpu, &sum_buf)?;
    let sum_sq = read_back(gpu, &sq_buf)?;
    let counters: Vec<u32> = bytemuck::pod_collect_to_vec(&read_back(gpu, &counter_buf)?);
    progress(total, total);
    let seconds = start.elapsed().as_secs_f64();
    let wide = |k: usize| counters[2 * k] as u64 | (counters[2 * k + 1] as u64) << 32;
    Ok(Accumulation {
        width: w,
        height: h,
        sum: bytemuck::pod_collect_to_vec(&sum),
        sum_sq: bytemuck::pod_collect_to_vec(&sum_sq),
        rays: RayCounts {
            camera: wide(0),
            shadow: wide(1),
            secondary: wide(2),
            nan_samples: wide(3),
            pruned_branches: wide(4),
            dropped_branches: wide(5),
            max_branch_weight: f32::from_bits(counters[12]),
            max_weight_sum: f32::from_bits(counters[13]),
        },
        seconds,
        dispatches: total as u32,
    })
}
