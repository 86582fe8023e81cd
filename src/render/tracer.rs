//! Progressive rendering: bounded dispatches (a tile × a few samples each) add samples to
//! per-pixel running sums; the host reads the sums back at the end.

use super::buffers::{SceneBuffers, entry, read_back, storage};
use super::checkpoint::{Checkpoint, RenderIdentity, stable_hash};
use super::device::Gpu;
use crate::error::{Error, Result};
use crate::gpu::GpuScene;
use crate::gpu::flatten::{FrameSettings, sampling_features, scene_info};
use crate::gpu::layout::{COUNTER_WORDS, GpuDispatch};
use crate::gpu::{Feature, Features};
use crate::scene::Scene;
use crate::scene::{FilterKind, SamplerKind};
use crate::shader::Kernel;
use bytemuck::Zeroable;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Largest Poisson-disk table; longer renders cycle through it.
pub const POISSON_TABLE_MAX: u32 = 1024;

/// Target duration of one pass: short enough for stop rules and progress to react and for
/// no dispatch to run long on a real GPU, long enough that waiting between passes is cheap.
pub const PASS_SECONDS: f64 = 0.1;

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
    /// Sample indices to take, `first_sample..sample_end` (default `0..spp`): a
    /// `--samples A..B` shard. `spp` stays the whole render's count, which sets the patterns.
    pub first_sample: u32,
    pub sample_end: Option<u32>,
    /// Render only these pixels: x, y, width, height (a `--tile` shard).
    pub region: Option<[u32; 4]>,
    /// Continue this saved accumulation (it must come from the same scene and settings).
    pub resume: Option<Arc<Checkpoint>>,
    /// Save the accumulation to this file every `checkpoint_seconds` and when stopping.
    pub checkpoint: Option<PathBuf>,
    pub checkpoint_seconds: f64,
    /// Set from outside (Ctrl-C) to stop after the current pass.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Stop after the first pass whose estimated RMSE is at most this (spp is the cap).
    pub target_error: Option<f32>,
    /// Stop after the first pass that ends past this many seconds (spp is the cap).
    pub time_limit: Option<f64>,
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
            target_error: None,
            time_limit: None,
            first_sample: 0,
            sample_end: None,
            region: None,
            resume: None,
            checkpoint: None,
            checkpoint_seconds: 60.0,
            interrupt: None,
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
            Features::full_for(scene.features)
        } else {
            scene
                .features
                .union(sampling_features(self.sampler, self.filter))
        }
    }

    /// Identifies the samples a render takes: the scene and every setting that changes
    /// them (the sample count only extends them). Checkpoints and partials carry it.
    /// Whether checkpoint `c` can continue into this render: same scene and settings,
    /// same tile and first sample, and an spp its sampler can go on to.
    /// `identity` is this render's ([`RenderOptions::identity`], which formats the whole
    /// scene: callers compute it once).
    pub fn check_resume(&self, identity: &RenderIdentity, c: &Checkpoint) -> Result<()> {
        let region = self.region.unwrap_or([0, 0, self.width, self.height]);
        let mut differences = Vec::new();
        if c.identity.key != identity.key {
            differences.push(
                c.identity
                    .differences(identity, "the checkpoint", "this render"),
            );
        }
        if c.region != region {
            differences.push(format!(
                "tile region {:?} in the checkpoint, {region:?} in this render",
                c.region
            ));
        }
        if c.sample_begin != self.first_sample {
            differences.push(format!(
                "first sample {} in the checkpoint, {} in this render",
                c.sample_begin, self.first_sample
            ));
        }
        if !differences.is_empty() {
            return Err(Error::Usage(format!(
                "the checkpoint comes from another scene or other settings ({}); resume with the ones it was made with",
                differences.join("; ")
            )));
        }
        if c.spp != self.spp && self.sampler.pattern_depends_on_spp() {
            return Err(Error::Usage(format!(
                "the checkpoint was rendered with {} spp and the {} sampler lays its pattern out for the whole sample count, so it cannot continue to {}; resume with --spp {}, or render with sampler sobol (the default) or random",
                c.spp,
                self.sampler.name(),
                self.spp,
                c.spp
            )));
        }
        Ok(())
    }

    /// What this render's samples depend on (everything but spp and the sample range).
    pub fn identity(&self, scene: &Scene) -> RenderIdentity {
        let scene_text = format!("{scene:?}");
        let settings = format!(
            "size {}x{}|seed {}|sampler {}|filter {}|max depth {}|min weight {}|adaptive {} {}|ray stack {}",
            self.width,
            self.height,
            self.seed,
            self.sampler.name(),
            self.filter.name(),
            self.max_depth,
            self.min_weight,
            self.adaptive_min_spp,
            self.adaptive_threshold,
            self.ray_stack_limit
        );
        RenderIdentity {
            key: stable_hash(&format!("{scene_text}|{settings}")),
            scene_key: stable_hash(&scene_text),
            settings,
        }
    }

    /// A one-pixel, one-sample copy that compiles and runs the same pipeline without
    /// touching checkpoints or stop rules: some drivers (lavapipe) compile at the first
    /// dispatch, and callers that time rendering do this first.
    pub fn warm_up(&self) -> RenderOptions {
        RenderOptions {
            width: 1,
            height: 1,
            spp: 1,
            first_sample: 0,
            sample_end: None,
            region: None,
            resume: None,
            checkpoint: None,
            interrupt: None,
            target_error: None,
            time_limit: None,
            ..self.clone()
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
        let end = self.sample_end.unwrap_or(self.spp);
        if self.first_sample >= end || end > self.spp {
            return Err(Error::Usage(format!(
                "the sample range {}..{end} is empty or beyond the render's {} spp",
                self.first_sample, self.spp
            )));
        }
        if let Some([x, y, w, h]) = self.region
            && (w == 0
                || h == 0
                || x as u64 + w as u64 > self.width as u64
                || y as u64 + h as u64 > self.height as u64)
        {
            return Err(Error::Usage(format!(
                "the tile {x},{y},{w},{h} is empty or outside the {}x{} image",
                self.width, self.height
            )));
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
        if self.sampler.pattern_depends_on_spp()
            && (self.target_error.is_some() || self.time_limit.is_some())
        {
            return Err(Error::Usage(format!(
                "the {} sampler lays its pattern out for exactly spp samples, so a render it stops early is not what it was made for and its error estimate is only an upper bound; use --sampler sobol (the default), adaptive or random with --target-error and --time-limit",
                self.sampler.name()
            )));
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
    /// The first pixel (x, y; row-major order) with a NaN/Inf sample, to start debugging
    /// from. Not kept in checkpoints; reported on its own in `--stats`.
    #[serde(skip)]
    pub first_nan_pixel: Option<[u32; 2]>,
}

impl RayCounts {
    /// The six counts in the order of the shader's counter slots.
    pub fn counts(&self) -> [u64; 6] {
        [
            self.camera,
            self.shadow,
            self.secondary,
            self.nan_samples,
            self.pruned_branches,
            self.dropped_branches,
        ]
    }

    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.secondary
    }
}

/// The accumulated result: per-pixel sums, from which the mean and its variance follow.
#[derive(Debug, Clone)]
pub struct Accumulation {
    pub width: u32,
    pub height: u32,
    /// Per pixel of `region` (row by row; the whole image unless it is a tile): sum of r,
    /// g, b and the sample count.
    pub sum: Vec<[f32; 4]>,
    /// Per pixel: sum of r², g², b² and the sample indices taken (kept or dropped as NaN).
    pub sum_sq: Vec<[f32; 4]>,
    /// Per pixel: sum of r, g, b and the count of the samples with odd indices (replicate
    /// 1 of the sequence samplers; replicate 0 is `sum` minus this).
    pub sum_odd: Vec<[f32; 4]>,
    /// The samples come from a sequence sampler's two replicates (see [`estimated_rmse`]).
    pub sequence: bool,
    pub rays: RayCounts,
    /// Seconds from the first dispatch to the readback.
    pub seconds: f64,
    pub dispatches: u32,
    /// Self-estimated RMSE of the image against the converged one (see [`estimated_rmse`]).
    pub estimated_rmse: f64,
    pub stopped_by: StopReason,
    /// Passes rendered (a pass adds the same samples to every tile).
    pub passes: u32,
    /// Sample indices `sample_begin..samples_done` have been taken (or skipped by the
    /// adaptive rule) for the pixels of `region`, of a render of `spp` samples.
    pub spp: u32,
    pub sample_begin: u32,
    pub samples_done: u32,
    pub region: [u32; 4],
    pub longest_pass_seconds: f64,
    /// Why the checkpoint (`RenderOptions::checkpoint`) could not be saved, if it could
    /// not: the render goes on and its image is still written; the caller reports this.
    pub checkpoint_error: Option<String>,
}

/// What ended a render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every requested sample was taken.
    SamplesDone,
    /// The estimated RMSE fell to the target.
    TargetError,
    /// The time limit ran out.
    TimeLimit,
    /// Interrupted from outside (Ctrl-C).
    Interrupted,
}

impl StopReason {
    pub fn describe(self) -> &'static str {
        match self {
            StopReason::SamplesDone => "all samples taken",
            StopReason::TargetError => "target error reached",
            StopReason::TimeLimit => "time limit reached",
            StopReason::Interrupted => "interrupted",
        }
    }
}

impl Accumulation {
    /// The accumulation as a checkpoint of the render `identity` describes.
    pub fn checkpoint(&self, identity: &RenderIdentity) -> Checkpoint {
        Checkpoint {
            identity: identity.clone(),
            width: self.width,
            height: self.height,
            sample_begin: self.sample_begin,
            samples_done: self.samples_done,
            region: self.region,
            spp: self.spp,
            seconds: self.seconds,
            rays: self.rays,
            sum: self.sum.clone(),
            sum_sq: self.sum_sq.clone(),
            sum_odd: self.sum_odd.clone(),
            sequence: self.sequence,
        }
    }

    /// Samples per pixel, averaged over the image (adaptive and early-stopped renders).
    pub fn mean_spp(&self) -> f64 {
        self.sum.iter().map(|s| s[3] as f64).sum::<f64>() / self.sum.len().max(1) as f64
    }

    /// Width and height of the pixels held (and of [`Accumulation::mean`]'s image): the
    /// region's, which is the image's unless the render was a tile.
    pub fn film_size(&self) -> (u32, u32) {
        (self.region[2], self.region[3])
    }

    /// Per-pixel mean radiance (linear RGB) over the region; black where no sample survived.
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
    if options.time_limit.is_some() {
        // Drivers that compile at the first dispatch (lavapipe: seconds for a large kernel
        // on a cold cache) would otherwise spend the time limit compiling: one pixel's
        // render through the same pipelines first, the estimate kernel included.
        let warm = RenderOptions {
            target_error: options.target_error.map(|_| f32::INFINITY),
            ..options.warm_up()
        };
        render(gpu, scene, gpu_scene, &warm, &mut |_, _| {})?;
    }
    let (w, h) = (options.width, options.height);
    let shader_features = options.shader_features(gpu_scene);
    let pipeline = gpu.pipeline(shader_features, Kernel::Render)?;
    let adaptive = options.sampler == SamplerKind::Adaptive;
    // The estimate kernel runs between passes only where something decides on it.
    let estimator = if adaptive || options.target_error.is_some() {
        Some(gpu.pipeline(shader_features, Kernel::Estimate)?)
    } else {
        None
    };
    let scene_buffers = SceneBuffers::upload(gpu, gpu_scene, shader_features)?;
    let info = scene_info(scene, gpu_scene, &options.frame());
    let region = options.region.unwrap_or([0, 0, w, h]);
    let [rx, ry, rw, rh] = region;
    let region_groups = (rw.div_ceil(8), rh.div_ceil(8));
    // The film holds the region's pixels only.
    let pixels = rw as u64 * rh as u64;
    check_film_size(gpu, rw, rh, options.region.is_some())?;
    let film_params = GpuDispatch {
        film_origin: [rx, ry],
        film_width: rw,
        ..GpuDispatch::zeroed()
    };

    let film = gpu.scoped("allocating the image", || -> Result<_> {
        let info_buf = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("scene info"),
                contents: bytemuck::bytes_of(&info),
                usage: wgpu::BufferUsages::STORAGE,
            });
        let dispatch_buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("dispatch"),
            size: std::mem::size_of::<GpuDispatch>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let zeros = vec![[0.0f32; 4]; pixels as usize];
        let resume = options.resume.as_deref();
        // A per-pixel sum buffer, from the checkpoint being resumed or from zero.
        let accumulation = |label: &str, saved: Option<&[[f32; 4]]>| {
            storage(
                gpu,
                label,
                saved.unwrap_or(&zeros),
                wgpu::BufferUsages::COPY_SRC,
            )
        };
        let sum = accumulation("accumulated sum", resume.map(|c| &c.sum[..]))?;
        let sq = accumulation("accumulated squares", resume.map(|c| &c.sum_sq[..]))?;
        let odd = accumulation("accumulated odd samples", resume.map(|c| &c.sum_odd[..]))?;
        let counters = storage(
            gpu,
            "ray counters",
            &initial_counters(resume),
            wgpu::BufferUsages::COPY_SRC,
        )?;
        // Poisson-disk table: only a shader with that sampler declares the binding.
        let poisson = if shader_features.contains(Feature::SamplerPoisson) {
            let (table, _) = crate::sampling::poisson_disk(
                options.spp.min(POISSON_TABLE_MAX),
                options.seed as u64,
            );
            Some(storage(
                gpu,
                "poisson table",
                &table,
                wgpu::BufferUsages::empty(),
            )?)
        } else {
            None
        };
        // The adaptive sampler's list of pixels that go on, and its length (bound wherever
        // the shader declares them, as the full shader does for any sampler).
        let (active, active_count) = if shader_features.contains(Feature::SamplerAdaptive) {
            let list = vec![
                0u32;
                if adaptive {
                    rw as usize * rh as usize
                } else {
                    1
                }
            ];
            (
                Some(storage(
                    gpu,
                    "active pixels",
                    &list,
                    wgpu::BufferUsages::empty(),
                )?),
                Some(storage(
                    gpu,
                    "active pixel count",
                    &[0u32],
                    wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                )?),
            )
        } else {
            (None, None)
        };
        let partials = storage(
            gpu,
            "error partial sums",
            &vec![[0f32; 2]; (region_groups.0 * region_groups.1) as usize + 1],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        let mut entries = vec![
            entry(0, &info_buf),
            entry(1, &dispatch_buf),
            entry(2, &sum),
            entry(3, &sq),
            entry(4, &counters),
            entry(5, &odd),
        ];
        if let Some(p) = &poisson {
            entries.push(entry(8, p));
        }
        if let Some(a) = &active {
            entries.push(entry(10, a));
        }
        let bind0 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let estimate_bind = estimator.as_ref().map(|e| {
            let mut entries = vec![
                entry(0, &info_buf),
                entry(1, &dispatch_buf),
                entry(2, &sum),
                entry(3, &sq),
                entry(5, &odd),
                entry(12, &partials),
            ];
            if let (Some(a), Some(c)) = (&active, &active_count) {
                entries.extend([entry(10, a), entry(11, c)]);
            }
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("estimate"),
                layout: &e.get_bind_group_layout(0),
                entries: &entries,
            })
        });
        Ok(Film {
            _info: info_buf,
            dispatch: dispatch_buf,
            sum,
            sq,
            odd,
            counters,
            _poisson: poisson,
            _active: active,
            active_count,
            partials,
            bind0,
            estimate_bind,
        })
    })??;
    let bind1 = gpu.scoped("binding the scene", || {
        scene_buffers.bind_group(gpu, &pipeline, Kernel::Render)
    })?;
    let submit = |params: GpuDispatch, groups: (u32, u32)| {
        gpu.queue
            .write_buffer(&film.dispatch, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &film.bind0, &[]);
            pass.set_bind_group(1, &bind1, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
        gpu.queue.submit([encoder.finish()])
    };
    // The image's estimated RMSE from the GPU's per-workgroup sums, and (adaptive) how many
    // pixels go on: a few bytes read back instead of the image.
    let estimate_on_gpu = || -> Result<(f64, u32)> {
        let (Some(estimator), Some(bind)) = (&estimator, &film.estimate_bind) else {
            unreachable!("the estimate kernel is built wherever it is used");
        };
        let params = GpuDispatch {
            tile_origin: [rx, ry],
            tile_size: [rw, rh],
            ..film_params
        };
        gpu.queue
            .write_buffer(&film.dispatch, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        if let Some(c) = &film.active_count {
            encoder.clear_buffer(c, 0, None);
        }
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(estimator);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(region_groups.0, region_groups.1, 1);
        }
        // The count goes into the last entry of the partials, so one readback has both.
        let groups = (region_groups.0 * region_groups.1) as u64;
        if let Some(c) = &film.active_count {
            encoder.copy_buffer_to_buffer(c, 0, &film.partials, groups * 8, 4);
        }
        gpu.queue.submit([encoder.finish()]);
        let partials: Vec<[f32; 2]> =
            bytemuck::pod_collect_to_vec(&read_back(gpu, &film.partials)?);
        let (total, known) = partials[..groups as usize]
            .iter()
            .fold((0.0f64, 0.0f64), |(t, k), p| {
                (t + p[0] as f64, k + p[1] as f64)
            });
        let active = partials[groups as usize][0].to_bits();
        let estimate = if known > 0.0 {
            (total / known).sqrt()
        } else {
            f64::NAN
        };
        Ok((estimate, active))
    };

    // Samples are added to each pixel in index order whatever the split into passes, so
    // the pass length can follow the measured speed without changing the image.
    let tile = options.tile_size.min(w.max(h));
    let tile_pixels = tile as u64 * tile as u64;
    let max_batch = (SAMPLES_PER_DISPATCH / tile_pixels).clamp(1, options.spp as u64) as u32;
    let tiles: Vec<(u32, u32)> = (0..rh.div_ceil(tile))
        .flat_map(|ty| (0..rw.div_ceil(tile)).map(move |tx| (rx + tx * tile, ry + ty * tile)))
        .collect();
    let region_pixels = rw as u64 * rh as u64;
    let total = options.spp as u64 * region_pixels;

    let identity = options.identity(scene);
    let (mut sample_begin, earlier_seconds) = match &options.resume {
        None => (options.first_sample, 0.0),
        Some(c) => {
            options.check_resume(&identity, c)?;
            (c.samples_done, c.seconds)
        }
    };
    let start = Instant::now();
    let mut last_save = Instant::now();
    let sequence = options.sampler.is_sequence();
    // The accumulation as it stands on the GPU.
    let snapshot = |samples_done: u32,
                    stopped_by: StopReason,
                    passes: u32,
                    longest_pass: f64,
                    dispatches: u32|
     -> Result<Accumulation> {
        let sum: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&read_back(gpu, &film.sum)?);
        let sum_sq: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&read_back(gpu, &film.sq)?);
        let sum_odd: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&read_back(gpu, &film.odd)?);
        let counters: Vec<u32> = bytemuck::pod_collect_to_vec(&read_back(gpu, &film.counters)?);
        let wide = |k: usize| counters[2 * k] as u64 | (counters[2 * k + 1] as u64) << 32;
        Ok(Accumulation {
            width: w,
            height: h,
            estimated_rmse: estimated_rmse(&sum, &sum_sq, &sum_odd, sequence),
            sum,
            sum_sq,
            sum_odd,
            sequence,
            rays: RayCounts {
                camera: wide(0),
                shadow: wide(1),
                secondary: wide(2),
                nan_samples: wide(3),
                pruned_branches: wide(4),
                dropped_branches: wide(5),
                max_branch_weight: f32::from_bits(counters[12]),
                max_weight_sum: f32::from_bits(counters[13]),
                first_nan_pixel: (counters[14] != 0).then(|| {
                    let index = u32::MAX - counters[14];
                    [index % w, index / w]
                }),
            },
            seconds: earlier_seconds + start.elapsed().as_secs_f64(),
            dispatches,
            stopped_by,
            passes,
            longest_pass_seconds: longest_pass,
            spp: options.spp,
            sample_begin: options.first_sample,
            samples_done,
            region,
            checkpoint_error: None,
        })
    };
    // A periodic checkpoint that cannot be saved (disk full, folder gone) must not cost the
    // render: it goes on, and the final save below says whether the checkpoint is current.
    // The periodic checkpoint, between passes (and adaptive rounds).
    let save_if_due = |last_save: &mut Instant,
                       samples_done: u32,
                       passes: u32,
                       longest_pass: f64,
                       dispatches: u32|
     -> Result<()> {
        if let Some(path) = &options.checkpoint
            && last_save.elapsed().as_secs_f64() >= options.checkpoint_seconds
        {
            let _ = snapshot(
                samples_done,
                StopReason::SamplesDone,
                passes,
                longest_pass,
                dispatches,
            )?
            .checkpoint(&identity)
            .save(path);
            *last_save = Instant::now();
        }
        Ok(())
    };
    let interrupted = || {
        options
            .interrupt
            .as_ref()
            .is_some_and(|i| i.load(Ordering::Relaxed))
    };
    let mut done = 0u32;
    let mut stopped_by = StopReason::SamplesDone;
    let mut passes = 0;
    let mut batch = 1u32;
    let mut longest_pass = 0.0f64;
    let validation = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let sample_end = options.sample_end.unwrap_or(options.spp);
    // Uniform passes: every pixel of the region takes the same samples. The adaptive
    // sampler starts so, up to its minimum sample count, then goes on in rounds below.
    let uniform_end = if adaptive {
        sample_end.min(options.adaptive_min_spp.max(2))
    } else {
        sample_end
    };
    let mut seconds_per_sample = f64::NAN;
    while sample_begin < uniform_end {
        let mut sample_count = batch.min(uniform_end - sample_begin);
        // The replicates' estimate is best balanced: decide after even sample counts.
        if sequence && sample_count > 1 && (sample_begin + sample_count) % 2 == 1 {
            sample_count -= 1;
        }
        let pass_start = Instant::now();
        let mut previous: Option<wgpu::SubmissionIndex> = None;
        for (k, &(x, y)) in tiles.iter().enumerate() {
            let params = GpuDispatch {
                tile_origin: [x, y],
                tile_size: [tile.min(rx + rw - x), tile.min(ry + rh - y)],
                sample_begin,
                sample_count,
                ..film_params
            };
            let index = submit(
                params,
                (
                    params.tile_size[0].div_ceil(8),
                    params.tile_size[1].div_ceil(8),
                ),
            );
            done += 1;
            // Keep one dispatch queued behind the running one: the GPU never idles and the
            // host knows how far it has got.
            if let Some(prev) = previous.replace(index) {
                wait(gpu, Some(prev))?;
                progress(
                    sample_begin as u64 * region_pixels
                        + k as u64 * tile_pixels * sample_count as u64,
                    total,
                );
            }
        }
        wait(gpu, None)?;
        passes += 1;
        sample_begin += sample_count;
        progress(sample_begin as u64 * region_pixels, total);
        // Aim the next pass at PASS_SECONDS, growing at most 4x at a time.
        let pass_seconds = pass_start.elapsed().as_secs_f64();
        longest_pass = longest_pass.max(pass_seconds);
        let per_sample = pass_seconds / sample_count as f64;
        seconds_per_sample = per_sample / region_pixels as f64;
        let wanted = (PASS_SECONDS / per_sample.max(1e-9)).floor() as u64;
        batch = wanted.clamp(1, (4 * sample_count as u64).min(max_batch as u64)) as u32;
        if sample_begin >= sample_end {
            break;
        }
        if interrupted() {
            stopped_by = StopReason::Interrupted;
            break;
        }
        save_if_due(&mut last_save, sample_begin, passes, longest_pass, done)?;
        if let Some(limit) = options.time_limit {
            // Stop when the time is up; otherwise size the next pass to end at the limit.
            let remaining = limit - start.elapsed().as_secs_f64();
            if remaining <= 0.5 * per_sample {
                stopped_by = StopReason::TimeLimit;
                break;
            }
            batch = batch.min(((remaining / per_sample).round() as u32).max(1));
        }
        if let Some(target) = options.target_error
            && !adaptive
        {
            let (estimate, _) = estimate_on_gpu()?;
            if estimate <= target as f64 {
                stopped_by = StopReason::TargetError;
                break;
            }
            // Error falls at least as 1/√n: do not overshoot the count that should reach it.
            if estimate.is_finite() {
                let needed = (sample_begin as f64 * (estimate / target as f64).powi(2)).ceil();
                batch = batch.min(((needed - sample_begin as f64).max(2.0)) as u32);
            }
        }
    }
    // Adaptive rounds: the estimate kernel lists the pixels whose neighbourhood is still
    // above the threshold, and each takes `step` more samples from its own count on. The
    // rounds' sizes follow from the sample count alone (never from timing), so the image
    // is the same however fast the device is.
    if adaptive && stopped_by == StopReason::SamplesDone && sample_begin >= uniform_end {
        loop {
            if sample_begin >= sample_end {
                break;
            }
            let (estimate, active) = estimate_on_gpu()?;
            if active == 0 {
                break;
            }
            if options
                .target_error
                .is_some_and(|target| estimate <= target as f64)
            {
                stopped_by = StopReason::TargetError;
                break;
            }
            let step = adaptive_step(sample_begin).min(sample_end - sample_begin);
            if let Some(limit) = options.time_limit {
                // Stop before a round that would end past the limit.
                let round = seconds_per_sample * active as f64 * step as f64;
                if start.elapsed().as_secs_f64() + round > limit {
                    stopped_by = StopReason::TimeLimit;
                    break;
                }
            }
            let round_start = Instant::now();
            let chunk = ((SAMPLES_PER_DISPATCH / step as u64).max(64) as u32).min(active);
            let mut list_begin = 0;
            let mut previous: Option<wgpu::SubmissionIndex> = None;
            while list_begin < active {
                let list_count = chunk.min(active - list_begin);
                let params = GpuDispatch {
                    sample_count: step,
                    list_begin,
                    list_count,
                    ..film_params
                };
                let index = submit(params, (list_count.div_ceil(64), 1));
                done += 1;
                list_begin += list_count;
                if let Some(prev) = previous.replace(index) {
                    wait(gpu, Some(prev))?;
                }
            }
            wait(gpu, None)?;
            let round_seconds = round_start.elapsed().as_secs_f64();
            longest_pass = longest_pass.max(round_seconds);
            seconds_per_sample = round_seconds / (active as f64 * step as f64);
            passes += 1;
            sample_begin += step;
            progress(sample_begin as u64 * region_pixels, total);
            if interrupted() {
                stopped_by = StopReason::Interrupted;
                break;
            }
            save_if_due(&mut last_save, sample_begin, passes, longest_pass, done)?;
        }
    }
    if let Some(e) = pollster::block_on(validation.pop()) {
        return Err(Error::Gpu(format!("rendering: {e}")));
    }
    progress(total, total);
    let mut acc = snapshot(sample_begin, stopped_by, passes, longest_pass, done)?;
    // The final save decides: once it succeeds, an earlier failed save no longer matters.
    if let Some(path) = &options.checkpoint {
        acc.checkpoint_error = match acc.checkpoint(&identity).save(path) {
            Ok(()) => None,
            Err(e) => Some(e.to_string()),
        };
    }
    Ok(acc)
}

/// Samples each adaptive round adds to the pixels that go on, after `n` per pixel: a
/// quarter more (at least 4, and even, so the two replicates stay balanced). A round costs
/// at most about a quarter of the render so far, and the rounds, each with its estimate
/// over the whole image, number about 4·log2(spp / 8) + 2.
pub fn adaptive_step(n: u32) -> u32 {
    ((n / 4).max(4) + 1) & !1
}

/// The GPU buffers of one render's film and the bind groups over them.
struct Film {
    _info: wgpu::Buffer,
    dispatch: wgpu::Buffer,
    sum: wgpu::Buffer,
    sq: wgpu::Buffer,
    odd: wgpu::Buffer,
    counters: wgpu::Buffer,
    _poisson: Option<wgpu::Buffer>,
    _active: Option<wgpu::Buffer>,
    active_count: Option<wgpu::Buffer>,
    partials: wgpu::Buffer,
    bind0: wgpu::BindGroup,
    estimate_bind: Option<wgpu::BindGroup>,
}

/// Counter words to start from: zero, or a checkpoint's counts.
fn initial_counters(resume: Option<&Checkpoint>) -> [u32; COUNTER_WORDS] {
    let mut words = [0u32; COUNTER_WORDS];
    if let Some(c) = resume {
        let r = &c.rays;
        for (k, v) in r.counts().into_iter().enumerate() {
            words[2 * k] = v as u32;
            words[2 * k + 1] = (v >> 32) as u32;
        }
        words[12] = r.max_branch_weight.to_bits();
        words[13] = r.max_weight_sum.to_bits();
    }
    words
}

/// Bytes of one accumulation buffer per pixel (a vec4f).
const FILM_BYTES_PER_PIXEL: u64 = 16;

/// The most pixels one render's film may hold on this device: each of its accumulation
/// buffers (a vec4f per pixel) must fit one storage binding. On lavapipe (128 MiB) that is
/// 8,388,608 pixels, a 2896×2896 image; larger images render as `--tile-region` shards.
pub fn max_film_pixels(limits: &wgpu::Limits) -> u64 {
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
        / FILM_BYTES_PER_PIXEL
}

/// Refuses a film the device cannot bind, naming the size and what to do instead.
fn check_film_size(gpu: &Gpu, width: u32, height: u32, is_tile: bool) -> Result<()> {
    let most = max_film_pixels(&gpu.device.limits());
    let pixels = width as u64 * height as u64;
    if pixels <= most {
        return Ok(());
    }
    let side = (most as f64).sqrt().floor() as u64;
    Err(Error::Usage(format!(
        "a {width}x{height} {} needs {} bytes per accumulated sum buffer, but {} binds at most {} bytes per buffer: at most {most} pixels (e.g. {side}x{side}) per render; {}",
        if is_tile { "tile" } else { "image" },
        pixels * FILM_BYTES_PER_PIXEL,
        gpu.info.name,
        most * FILM_BYTES_PER_PIXEL,
        if is_tile {
            "use smaller tiles"
        } else {
            "render it in tiles (--tile-region X,Y,W,H --partial FILE each) and join them with prism merge"
        }
    )))
}

/// Blocks until `submission` (or everything submitted) has finished.
fn wait(gpu: &Gpu, submission: Option<wgpu::SubmissionIndex>) -> Result<()> {
    gpu.device
        .poll(wgpu::PollType::Wait {
            submission_index: submission,
            timeout: None,
        })
        .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
    gpu.check_lost()
}

/// The image's RMSE as the samples themselves estimate it: per pixel the variance of its
/// mean (averaged over channels), averaged over the image, and the square root of that.
/// With the sequence samplers (`sequence`) the variance comes from the spread between the
/// two replicates' means (randomised QMC, valid for stratified samples); otherwise it is
/// s²/n with s² the unbiased sample variance (exact for independent samples, an upper bound
/// for stratified ones). Pixels whose samples cannot tell are left out; NaN if none can.
/// The estimate kernel (shaders/estimate.wgsl) computes the same per-pixel value.
pub fn estimated_rmse(
    sum: &[[f32; 4]],
    sum_sq: &[[f32; 4]],
    sum_odd: &[[f32; 4]],
    sequence: bool,
) -> f64 {
    let (mut total, mut count) = (0.0f64, 0usize);
    for ((s, q), o) in sum.iter().zip(sum_sq).zip(sum_odd) {
        if let Some(e) = pixel_variance(s, q, o, sequence) {
            total += e;
            count += 1;
        }
    }
    if count == 0 {
        f64::NAN
    } else {
        (total / count as f64).sqrt()
    }
}

/// One pixel's estimated variance of its mean, averaged over channels (see
/// [`estimated_rmse`]); `None` when its samples cannot tell.
pub fn pixel_variance(
    sum: &[f32; 4],
    sq: &[f32; 4],
    odd: &[f32; 4],
    sequence: bool,
) -> Option<f64> {
    let n = sum[3] as f64;
    if sequence {
        let n_b = odd[3] as f64;
        let n_a = n - n_b;
        if n_a < 1.0 || n_b < 1.0 {
            return None;
        }
        let scale = 0.5 * (n_a * n_a + n_b * n_b) / (n * n);
        let e = (0..3)
            .map(|c| {
                let d = (sum[c] as f64 - odd[c] as f64) / n_a - odd[c] as f64 / n_b;
                d * d * scale
            })
            .sum::<f64>();
        return Some(e / 3.0);
    }
    if n < 2.0 {
        return None;
    }
    let e = (0..3)
        .map(|c| {
            let mean = sum[c] as f64 / n;
            ((sq[c] as f64 - n * mean * mean) / (n - 1.0)).max(0.0) / n
        })
        .sum::<f64>();
    Some(e / 3.0)
}
