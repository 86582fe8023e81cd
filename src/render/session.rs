//! A render session: what one render needs on the device (its pipelines, the scene's
//! buffers, the film and the bind groups over them) made once. Passes add samples on the
//! GPU; the film stays there and is read back only when asked. `render()`, the preview
//! and everything built on them drive a session.

use super::aov::LayerSums;
use super::buffers::{SceneBuffers, bind_group, read_back, storage};
use super::checkpoint::Checkpoint;
use super::counts::RayCounts;
use super::device::Gpu;
use super::dispatch::{DispatchClock, DispatchReport, PassCursor};
use super::progressive::{POISSON_TABLE_MAX, RenderOptions};
use crate::error::{Error, Result};
use crate::gpu::Features;
use crate::gpu::GpuScene;
use crate::gpu::bindings::FRAME_GROUP;
use crate::gpu::flatten::{frame_info, scene_info};
use crate::gpu::layout::{
    COUNT_CAMERA, COUNT_DROPPED, COUNT_NAN, COUNT_PRUNED, COUNT_SECONDARY, COUNT_SHADOW,
    GpuCounters, GpuDispatch, GpuSceneInfo,
};
use crate::scene::{Camera, RenderSettings, SamplerKind, Scene};
use crate::shader::Kernel;
use bytemuck::Zeroable;
use std::cell::Cell;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;
use wgpu::util::DeviceExt;

/// The film's per-pixel sums and the ray counters, as read back.
pub struct FilmSums {
    /// Per pixel of the region (row by row): sum of r, g, b and the sample count.
    pub sum: Vec<[f32; 4]>,
    /// Per pixel: sum of r², g², b² and the sample indices taken.
    pub sum_sq: Vec<[f32; 4]>,
    /// Per pixel: sum of r, g, b and the count of the odd-indexed samples.
    pub sum_odd: Vec<[f32; 4]>,
    /// The first-hit output layers' sums, where the render has them.
    pub layers: LayerSums,
    pub rays: RayCounts,
}

/// One render's device state. The film covers `region` of a `width`×`height` image.
pub struct Session<'g> {
    gpu: &'g Gpu,
    pipeline: Arc<wgpu::ComputePipeline>,
    estimator: Option<Arc<wgpu::ComputePipeline>>,
    _scene_buffers: SceneBuffers,
    scene_bind: wgpu::BindGroup,
    film: Film,
    /// What the session renders (its seed the current frame's).
    settings: RenderSettings,
    region: [u32; 4],
    tile: u32,
    /// The render kernel's workgroup (x, y invocations).
    workgroup: [u32; 2],
    /// Sizes each dispatch to the time budget from the cost of those before it.
    clock: DispatchClock,
    /// GPU timestamps around each dispatch, where the device writes them.
    timestamps: Option<Timestamps>,
    film_params: GpuDispatch,
    /// Which tiles the next estimate visits.
    estimate_tiles: Cell<EstimateTiles>,
    /// The adaptive decision's threshold in the scene info: the settings' unless a
    /// target-error render lowered it (`set_adaptive_threshold`).
    adaptive_threshold: Cell<f32>,
    /// The render's last sample index + 1: no pixel takes samples past it.
    sample_end: u32,
}

/// The estimate's progress through its rounds: its round count, and how many tiles the
/// last estimate listed for the next, valid while only its active pixels take samples
/// (adaptive rounds); `None` after any other samples, so every tile is visited.
#[derive(Clone, Copy, Default)]
struct EstimateTiles {
    round: u32,
    listed: Option<u32>,
}

/// The first-hit output layers' sum buffers, those the render asks for.
#[derive(Default)]
struct LayerBuffers {
    albedo: Option<wgpu::Buffer>,
    normal: Option<wgpu::Buffer>,
    depth: Option<wgpu::Buffer>,
    position: Option<wgpu::Buffer>,
    primitive: Option<wgpu::Buffer>,
}

impl LayerBuffers {
    /// Zeroed sums for the layers the shader for `features` declares.
    fn new(gpu: &Gpu, features: Features, pixels: usize) -> Result<LayerBuffers> {
        use crate::gpu::bindings::{
            AOV_ALBEDO, AOV_DEPTH, AOV_NORMAL, AOV_POSITION, AOV_PRIMITIVE, Binding,
        };
        let usage = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let zeroed = |binding: &Binding, label: &str, bytes_per_pixel: usize| {
            (binding.used)(features)
                .then(|| storage(gpu, label, &vec![0u8; pixels * bytes_per_pixel], usage))
                .transpose()
        };
        Ok(LayerBuffers {
            albedo: zeroed(&AOV_ALBEDO, "albedo layer", 16)?,
            normal: zeroed(&AOV_NORMAL, "normal layer", 16)?,
            depth: zeroed(&AOV_DEPTH, "depth layer", 8)?,
            position: zeroed(&AOV_POSITION, "position layer", 16)?,
            primitive: zeroed(&AOV_PRIMITIVE, "primitive layer", 4)?,
        })
    }

    fn all(&self) -> impl Iterator<Item = &wgpu::Buffer> {
        [
            &self.albedo,
            &self.normal,
            &self.depth,
            &self.position,
            &self.primitive,
        ]
        .into_iter()
        .flatten()
    }

    fn read(&self, gpu: &Gpu) -> Result<LayerSums> {
        fn sums<T: bytemuck::Pod>(gpu: &Gpu, b: &Option<wgpu::Buffer>) -> Result<Option<Vec<T>>> {
            b.as_ref()
                .map(|b| Ok(bytemuck::pod_collect_to_vec(&read_back(gpu, b)?)))
                .transpose()
        }
        Ok(LayerSums {
            albedo: sums(gpu, &self.albedo)?,
            normal: sums(gpu, &self.normal)?,
            depth: sums(gpu, &self.depth)?,
            position: sums(gpu, &self.position)?,
            primitive: sums(gpu, &self.primitive)?,
        })
    }
}

/// The GPU buffers of a session's film and the bind groups over them.
struct Film {
    scene_info: wgpu::Buffer,
    frame_info: wgpu::Buffer,
    dispatch: wgpu::Buffer,
    sum: wgpu::Buffer,
    sq: wgpu::Buffer,
    odd: wgpu::Buffer,
    layers: LayerBuffers,
    counters: wgpu::Buffer,
    poisson: Option<wgpu::Buffer>,
    _active: Option<wgpu::Buffer>,
    active_count: Option<wgpu::Buffer>,
    /// The adaptive estimate's tile lists and the marks behind them.
    tile_lists: Option<wgpu::Buffer>,
    _tile_marks: Option<wgpu::Buffer>,
    partials: wgpu::Buffer,
    bind0: wgpu::BindGroup,
    estimate_bind: Option<wgpu::BindGroup>,
}

impl<'g> Session<'g> {
    /// Compiles (or finds) the pipelines, uploads the scene and allocates the film: zeroed,
    /// or holding `options.resume`'s sums. The estimate kernel is built when `estimate` or
    /// the adaptive sampler asks for it.
    pub fn new(
        gpu: &'g Gpu,
        scene: &Scene,
        gpu_scene: &GpuScene,
        options: &RenderOptions,
        estimate: bool,
    ) -> Result<Session<'g>> {
        let (w, h) = (options.settings.width, options.settings.height);
        let shader_features = options.shader_features(gpu_scene);
        let workgroup = options.workgroup.unwrap_or(gpu.tuning.render_workgroup);
        let adaptive = options.settings.sampler == SamplerKind::Adaptive;
        // The two kernels compile side by side: most of a warm start is the driver's
        // compile (lavapipe lowers the whole shader again even when its cache holds the
        // machine code), and the estimate kernel need not wait for the render kernel's.
        let (pipeline, estimator) = std::thread::scope(|threads| {
            let estimator = (adaptive || estimate)
                .then(|| threads.spawn(|| gpu.pipeline(shader_features, Kernel::Estimate)));
            let pipeline = gpu.pipeline_sized(shader_features, Kernel::Render, workgroup);
            let estimator = estimator
                .map(|compiling| {
                    compiling.join().unwrap_or_else(|_| {
                        Err(Error::Gpu("compiling the estimate kernel panicked".into()))
                    })
                })
                .transpose();
            (pipeline, estimator)
        });
        let (pipeline, estimator) = (pipeline?, estimator?);
        let scene_buffers = SceneBuffers::upload(gpu, gpu_scene, shader_features)?;
        let region = options.region.unwrap_or([0, 0, w, h]);
        let [rx, ry, rw, rh] = region;
        check_film_size(gpu, rw, rh, options.region.is_some())?;
        let film_params = GpuDispatch {
            film_origin: [rx, ry],
            film_width: rw,
            ..GpuDispatch::zeroed()
        };
        let film = gpu.scoped("allocating the image", || {
            Film::new(
                gpu,
                scene,
                gpu_scene,
                options,
                shader_features,
                &pipeline,
                estimator.as_deref(),
            )
        })??;
        let scene_bind = scene_buffers.bind_group(gpu, &pipeline, Kernel::Render)?;
        Ok(Session {
            gpu,
            pipeline,
            estimator,
            _scene_buffers: scene_buffers,
            scene_bind,
            film,
            settings: options.settings.clone(),
            region,
            tile: options
                .tile_size
                .unwrap_or(gpu.tuning.tile_size)
                .clamp(1, w.max(h)),
            workgroup,
            clock: DispatchClock::new(
                options
                    .dispatch_seconds
                    .unwrap_or(gpu.tuning.dispatch_seconds),
            ),
            timestamps: Timestamps::new(gpu),
            film_params,
            estimate_tiles: Cell::default(),
            adaptive_threshold: Cell::new(options.settings.adaptive_threshold),
            sample_end: options.sample_end.unwrap_or(options.settings.spp),
        })
    }

    /// The render kernel's workgroup, x by y invocations.
    pub fn workgroup(&self) -> [u32; 2] {
        self.workgroup
    }

    /// Side of the square tiles that bound one dispatch's pixels.
    pub fn tile_size(&self) -> u32 {
        self.tile
    }

    /// The measured cost of this session's dispatches and the budget they are sized to.
    pub fn dispatch_clock(&self) -> &DispatchClock {
        &self.clock
    }

    /// How this session cuts its work into dispatches, and the longest so far.
    pub fn dispatch_report(&self) -> DispatchReport {
        DispatchReport {
            budget_seconds: self.clock.budget_seconds(),
            longest_seconds: self.clock.longest_seconds(),
            workgroup: self.workgroup,
            tile_size: self.tile,
            // GPU timestamps, or the wall clock between completions.
            timing: if self.timestamps.is_some() {
                "timestamps"
            } else {
                "wall clock"
            },
        }
    }

    /// The device the session renders on.
    pub fn gpu(&self) -> &'g Gpu {
        self.gpu
    }

    /// The pixels the film holds: x, y, width, height in the image.
    pub fn region(&self) -> [u32; 4] {
        self.region
    }

    /// Adds samples `begin..begin + count` to the pixels of `area` (x, y, width, height,
    /// inside the film's region), tile by tile, each dispatch sized to the time budget
    /// ([`DispatchClock`]); `after(done)` is called as each completes with the
    /// pixel-samples finished so far in this call. Returns the dispatches it took.
    pub fn add_samples(
        &self,
        area: [u32; 4],
        begin: u32,
        count: u32,
        after: &mut dyn FnMut(u64),
    ) -> Result<u32> {
        self.every_tile_changed();
        let mut cursor = PassCursor::new(area, self.tile, begin, count);
        let [wx, wy] = self.workgroup;
        self.run_dispatches(
            &mut |allowance| {
                let d = cursor.next(allowance)?;
                let [x, y, w, h] = d.rect;
                let params = GpuDispatch {
                    tile_origin: [x, y],
                    tile_size: [w, h],
                    sample_begin: d.sample_begin,
                    sample_count: d.sample_count,
                    ..self.film_params
                };
                Some((params, (w.div_ceil(wx), h.div_ceil(wy)), d.work()))
            },
            after,
        )
    }

    /// One adaptive round: each of the first `active` pixels of the list the last
    /// [`Session::estimate`] made takes a quarter more samples from its own count on
    /// (`adaptive_round_samples` in shaders/film.wgsl, never past the render's sample
    /// end), in runs of the list sized to the time budget for `step` samples a pixel, the
    /// most any takes. Returns the dispatches it took.
    pub fn add_adaptive_round(&self, active: u32, step: u32) -> Result<u32> {
        let threads = self.workgroup[0] * self.workgroup[1];
        let most = self
            .gpu
            .device
            .limits()
            .max_compute_workgroups_per_dimension as u64
            * threads as u64;
        let mut list_begin = 0;
        self.run_dispatches(
            &mut |allowance| {
                if list_begin >= active {
                    return None;
                }
                let fit = (allowance / step.max(1) as u64).clamp(1, most);
                let list_count = (fit.min((active - list_begin) as u64)) as u32;
                let params = GpuDispatch {
                    sample_count: self.sample_end,
                    list_begin,
                    list_count,
                    ..self.film_params
                };
                list_begin += list_count;
                Some((
                    params,
                    (list_count.div_ceil(threads), 1),
                    list_count as u64 * step as u64,
                ))
            },
            &mut |_| {},
        )
    }

    /// Submits the dispatches `next(allowance)` gives (its parameters, workgroup counts and
    /// pixel-samples) until it gives none, keeping one queued behind the running one so
    /// the device never idles; each is timed as it completes, and `after` told the
    /// pixel-samples done so far.
    fn run_dispatches(
        &self,
        next: &mut dyn FnMut(u64) -> Option<Planned>,
        after: &mut dyn FnMut(u64),
    ) -> Result<u32> {
        let mut in_flight: VecDeque<InFlight> = VecDeque::new();
        let mut last_completion = Instant::now();
        let mut dispatches = 0u32;
        let mut done = 0u64;
        loop {
            // Before any dispatch is measured, the next waits for the first's time.
            let waits = in_flight.len() == 2 || !self.clock.is_measured();
            if let Some(d) = in_flight.pop_front_if(|_| waits) {
                done += d.work;
                self.complete(d, &mut last_completion)?;
                after(done);
            }
            let Some((params, groups, work)) = next(self.clock.allowance()) else {
                break;
            };
            let slot = (dispatches % 2) as usize;
            let index = self.submit(params, groups, slot);
            in_flight.push_back(InFlight {
                index,
                work,
                slot,
                submitted: Instant::now(),
            });
            dispatches += 1;
        }
        while let Some(d) = in_flight.pop_front() {
            done += d.work;
            self.complete(d, &mut last_completion)?;
            after(done);
        }
        Ok(dispatches)
    }

    /// Waits for a dispatch and notes its duration: from its GPU timestamps, else from the
    /// later of its submission and the completion before it to its own completion.
    fn complete(&self, d: InFlight, last_completion: &mut Instant) -> Result<()> {
        wait(self.gpu, Some(d.index))?;
        let now = Instant::now();
        let wall = now.duration_since(d.submitted.max(*last_completion));
        *last_completion = now;
        let seconds = self
            .timestamps
            .as_ref()
            .and_then(|t| t.seconds(self.gpu, d.slot))
            .unwrap_or(wall.as_secs_f64());
        self.clock.record(d.work, seconds);
        Ok(())
    }

    fn submit(
        &self,
        params: GpuDispatch,
        groups: (u32, u32),
        slot: usize,
    ) -> wgpu::SubmissionIndex {
        let gpu = self.gpu;
        gpu.queue
            .write_buffer(&self.film.dispatch, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let timestamp_writes = self.timestamps.as_ref().map(|t| t.writes(slot));
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("render"),
                timestamp_writes,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.film.bind0, &[]);
            pass.set_bind_group(1, &self.scene_bind, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
        if let Some(t) = &self.timestamps {
            t.resolve(&mut encoder, slot);
        }
        gpu.queue.submit([encoder.finish()])
    }

    /// The image's estimated RMSE from the GPU's per-workgroup sums, and (adaptive) how
    /// many pixels go on, listing them for [`Session::add_adaptive_round`]: a few bytes
    /// read back instead of the image. Needs the estimate kernel ([`Session::new`]).
    pub fn estimate(&self) -> Result<(f64, u32)> {
        let (Some(estimator), Some(bind)) = (&self.estimator, &self.film.estimate_bind) else {
            return Err(Error::Gpu(
                "the session was made without the estimate kernel".into(),
            ));
        };
        let gpu = self.gpu;
        let [rx, ry, rw, rh] = self.region;
        let tiles = (rw.div_ceil(8), rh.div_ceil(8));
        let group_count = (tiles.0 * tiles.1) as u64;
        // The adaptive estimate visits the tiles the last one listed when only the active
        // pixels have taken samples since (shaders/estimate.wgsl), else every tile.
        let round = self.estimate_tiles.get().round + 1;
        let listed = self.tiles_listed();
        let most = gpu.device.limits().max_compute_workgroups_per_dimension;
        let groups = match listed {
            Some(n) => (n.min(most), n.div_ceil(most)),
            None => tiles,
        };
        let params = GpuDispatch {
            tile_origin: [rx, ry],
            tile_size: [rw, rh],
            sample_count: self.sample_end,
            list_count: listed.unwrap_or(0),
            estimate_round: round,
            ..self.film_params
        };
        gpu.queue
            .write_buffer(&self.film.dispatch, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        if let Some(c) = &self.film.active_count {
            encoder.clear_buffer(c, 0, None);
        }
        // The next round's list starts empty.
        let next_count = 4 * ((round + 1) % 2) as u64;
        if let Some(t) = &self.film.tile_lists {
            encoder.clear_buffer(t, next_count, Some(4));
        }
        if groups.0 * groups.1 > 0 {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(estimator);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
        // The counts go into the last entry of the partials, so one readback has all.
        if let Some(c) = &self.film.active_count {
            encoder.copy_buffer_to_buffer(c, 0, &self.film.partials, group_count * 8, 4);
        }
        if let Some(t) = &self.film.tile_lists {
            encoder.copy_buffer_to_buffer(
                t,
                next_count,
                &self.film.partials,
                group_count * 8 + 4,
                4,
            );
        }
        gpu.queue.submit([encoder.finish()]);
        let partials: Vec<[f32; 2]> =
            bytemuck::pod_collect_to_vec(&read_back(gpu, &self.film.partials)?);
        let (total, known) = partials[..group_count as usize]
            .iter()
            .fold((0.0f64, 0.0f64), |(t, k), p| {
                (t + p[0] as f64, k + p[1] as f64)
            });
        let active = partials[group_count as usize][0].to_bits();
        self.estimate_tiles.set(EstimateTiles {
            round,
            listed: Some(partials[group_count as usize][1].to_bits()),
        });
        let estimate = if known > 0.0 {
            (total / known).sqrt()
        } else {
            f64::NAN
        };
        Ok((estimate, active))
    }

    /// [`Session::estimate`] visiting every tile, as it does after uniform samples: what
    /// the adaptive rounds' estimates over listed tiles must agree with (tests).
    pub fn estimate_every_tile(&self) -> Result<(f64, u32)> {
        self.every_tile_changed();
        self.estimate()
    }

    /// How many tiles the next estimate visits: `None` for every tile.
    pub fn tiles_listed(&self) -> Option<u32> {
        self.estimate_tiles
            .get()
            .listed
            .filter(|_| self.film.tile_lists.is_some())
    }

    /// The ray counters alone (a few words read back).
    pub fn ray_counts(&self) -> Result<RayCounts> {
        let words = read_back(self.gpu, &self.film.counters)?;
        let c: GpuCounters = bytemuck::pod_read_unaligned(&words);
        let wide = |slot: u32| {
            let [low, high] = c.counts[slot as usize];
            low as u64 | (high as u64) << 32
        };
        let w = self.settings.width;
        Ok(RayCounts {
            camera: wide(COUNT_CAMERA),
            shadow: wide(COUNT_SHADOW),
            secondary: wide(COUNT_SECONDARY),
            nan_samples: wide(COUNT_NAN),
            pruned_branches: wide(COUNT_PRUNED),
            dropped_branches: wide(COUNT_DROPPED),
            max_branch_weight: f32::from_bits(c.max_branch_weight),
            max_weight_sum: f32::from_bits(c.max_weight_sum),
            first_nan_pixel: (c.first_nan_pixel != 0).then(|| {
                let index = u32::MAX - c.first_nan_pixel;
                [index % w, index / w]
            }),
        })
    }

    /// The film's sums and the counters, read back.
    pub fn read(&self) -> Result<FilmSums> {
        let gpu = self.gpu;
        Ok(FilmSums {
            sum: bytemuck::pod_collect_to_vec(&read_back(gpu, &self.film.sum)?),
            sum_sq: bytemuck::pod_collect_to_vec(&read_back(gpu, &self.film.sq)?),
            sum_odd: bytemuck::pod_collect_to_vec(&read_back(gpu, &self.film.odd)?),
            layers: self.film.layers.read(gpu)?,
            rays: self.ray_counts()?,
        })
    }

    /// Starts the film over for another frame: `camera` (in render space) and `seed`
    /// replace the frame's constants (and the seed's Poisson-disk table), every sum and
    /// counter is zero. The scene and the other settings stay the session's.
    pub fn restart(&mut self, camera: &Camera, seed: u32) -> Result<()> {
        let gpu = self.gpu;
        let reseeded = seed != self.settings.seed;
        self.settings.seed = seed;
        let frame = frame_info(camera, &self.settings);
        gpu.queue
            .write_buffer(&self.film.frame_info, 0, bytemuck::bytes_of(&frame));
        if let (true, Some(table)) = (reseeded, &self.film.poisson) {
            let (points, _) = poisson_table(&self.settings);
            gpu.queue
                .write_buffer(table, 0, bytemuck::cast_slice(&points));
        }
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        for buffer in [
            &self.film.sum,
            &self.film.sq,
            &self.film.odd,
            &self.film.counters,
        ]
        .into_iter()
        .chain(self.film.layers.all())
        {
            encoder.clear_buffer(buffer, 0, None);
        }
        gpu.queue.submit([encoder.finish()]);
        self.every_tile_changed();
        self.set_adaptive_threshold(self.settings.adaptive_threshold);
        Ok(())
    }

    /// The threshold the adaptive sampler's next estimate decides with. Every tile's
    /// decision changes with it, so the next estimate visits every tile.
    pub fn set_adaptive_threshold(&self, threshold: f32) {
        if threshold == self.adaptive_threshold.get() {
            return;
        }
        self.adaptive_threshold.set(threshold);
        let offset = std::mem::offset_of!(GpuSceneInfo, adaptive_threshold) as u64;
        self.gpu.queue.write_buffer(
            &self.film.scene_info,
            offset,
            bytemuck::bytes_of(&threshold),
        );
        self.every_tile_changed();
    }

    /// The threshold the adaptive sampler decides with now.
    pub fn adaptive_threshold(&self) -> f32 {
        self.adaptive_threshold.get()
    }

    /// After samples outside the adaptive list, the next estimate visits every tile.
    fn every_tile_changed(&self) {
        self.estimate_tiles.set(EstimateTiles {
            listed: None,
            ..self.estimate_tiles.get()
        });
    }

    /// The film's sums buffer (r, g, b, count per pixel of the region), for a caller that
    /// draws it on the GPU (the preview) with a read-only storage binding.
    pub fn sum_buffer(&self) -> &wgpu::Buffer {
        &self.film.sum
    }
}

impl Film {
    fn new(
        gpu: &Gpu,
        scene: &Scene,
        gpu_scene: &GpuScene,
        options: &RenderOptions,
        shader_features: Features,
        pipeline: &wgpu::ComputePipeline,
        estimator: Option<&wgpu::ComputePipeline>,
    ) -> Result<Film> {
        let settings = &options.settings;
        let [_, _, rw, rh] = options
            .region
            .unwrap_or([0, 0, settings.width, settings.height]);
        let pixels = rw as usize * rh as usize;
        let adaptive = settings.sampler == SamplerKind::Adaptive;
        let constants = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            gpu.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage: wgpu::BufferUsages::STORAGE | usage,
                })
        };
        // COPY_DST: a target-error render lowers the adaptive threshold in it.
        let info_buf = constants(
            "scene info",
            bytemuck::bytes_of(&scene_info(scene, gpu_scene, settings)),
            wgpu::BufferUsages::COPY_DST,
        );
        let frame_buf = constants(
            "frame info",
            bytemuck::bytes_of(&frame_info(&scene.camera, settings)),
            wgpu::BufferUsages::COPY_DST,
        );
        let dispatch_buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("dispatch"),
            size: std::mem::size_of::<GpuDispatch>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let zeros = vec![[0.0f32; 4]; pixels];
        let resume = options.resume.as_deref();
        // A per-pixel sum buffer, from the checkpoint being resumed or from zero.
        let accumulation = |label: &str, saved: Option<&[[f32; 4]]>| {
            storage(
                gpu,
                label,
                saved.unwrap_or(&zeros),
                wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            )
        };
        let sum = accumulation("accumulated sum", resume.map(|c| &c.sum[..]))?;
        let sq = accumulation("accumulated squares", resume.map(|c| &c.sum_sq[..]))?;
        let odd = accumulation("accumulated odd samples", resume.map(|c| &c.sum_odd[..]))?;
        // The output layers start from zero: checkpoints hold the beauty's sums only, and
        // the caller refuses a resume with first-hit layers.
        let layers = LayerBuffers::new(gpu, shader_features, pixels)?;
        let counters = storage(
            gpu,
            "ray counters",
            &[initial_counters(resume)],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        // Poisson-disk table: only a shader with that sampler declares the binding.
        let poisson = if (crate::gpu::bindings::POISSON_POINTS.used)(shader_features) {
            let (table, _) = poisson_table(settings);
            Some(storage(
                gpu,
                "poisson table",
                &table,
                wgpu::BufferUsages::COPY_DST,
            )?)
        } else {
            None
        };
        // The adaptive sampler's list of pixels that go on, and its length (bound wherever
        // the shader declares them, as the full shader does for any sampler).
        let (active, active_count) = if (crate::gpu::bindings::ACTIVE_PIXELS.used)(shader_features)
        {
            let list = vec![0u32; if adaptive { pixels } else { 1 }];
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
        let groups = rw.div_ceil(8) as usize * rh.div_ceil(8) as usize;
        // Two lists of tiles after their two counts, and a mark per tile (estimate.wgsl).
        let (tile_lists, tile_marks) =
            if (crate::gpu::bindings::ESTIMATE_TILES.used)(shader_features) {
                (
                    Some(storage(
                        gpu,
                        "estimate tile lists",
                        &vec![0u32; 2 + 2 * groups],
                        wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                    )?),
                    Some(storage(
                        gpu,
                        "estimate tile marks",
                        &vec![0u32; groups],
                        wgpu::BufferUsages::empty(),
                    )?),
                )
            } else {
                (None, None)
            };
        let partials = storage(
            gpu,
            "error partial sums",
            &vec![[0f32; 2]; groups + 1],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        let frame_buffers = {
            use crate::gpu::bindings::*;
            [
                (&SCENE_INFO, Some(&info_buf)),
                (&FRAME_INFO, Some(&frame_buf)),
                (&DISPATCH, Some(&dispatch_buf)),
                (&ACCUM_SUM, Some(&sum)),
                (&ACCUM_SQ, Some(&sq)),
                (&COUNTERS, Some(&counters)),
                (&ACCUM_ODD, Some(&odd)),
                (&POISSON_POINTS, poisson.as_ref()),
                (&ACTIVE_PIXELS, active.as_ref()),
                (&ACTIVE_COUNT, active_count.as_ref()),
                (&ERROR_PARTIALS, Some(&partials)),
                (&ESTIMATE_TILES, tile_lists.as_ref()),
                (&TILE_MARKS, tile_marks.as_ref()),
                (&AOV_ALBEDO, layers.albedo.as_ref()),
                (&AOV_NORMAL, layers.normal.as_ref()),
                (&AOV_DEPTH, layers.depth.as_ref()),
                (&AOV_POSITION, layers.position.as_ref()),
                (&AOV_PRIMITIVE, layers.primitive.as_ref()),
            ]
        };
        let bind0 = bind_group(
            gpu,
            pipeline,
            "frame",
            (FRAME_GROUP, Kernel::Render, shader_features),
            &frame_buffers,
        )?;
        let estimate_bind = estimator
            .map(|e| {
                bind_group(
                    gpu,
                    e,
                    "estimate",
                    (FRAME_GROUP, Kernel::Estimate, shader_features),
                    &frame_buffers,
                )
            })
            .transpose()?;
        Ok(Film {
            scene_info: info_buf,
            frame_info: frame_buf,
            dispatch: dispatch_buf,
            sum,
            sq,
            odd,
            layers,
            counters,
            poisson,
            _active: active,
            active_count,
            tile_lists,
            _tile_marks: tile_marks,
            partials,
            bind0,
            estimate_bind,
        })
    }
}

/// The Poisson-disk table of `settings`' sample count and seed.
fn poisson_table(settings: &RenderSettings) -> (Vec<[f32; 2]>, f32) {
    crate::sampling::poisson_disk(settings.spp.min(POISSON_TABLE_MAX), settings.seed as u64)
}

/// The counters to start from: zero, or a checkpoint's counts.
fn initial_counters(resume: Option<&Checkpoint>) -> GpuCounters {
    let mut c = GpuCounters::zeroed();
    if let Some(r) = resume.map(|c| &c.rays) {
        for (slot, v) in r.counts().into_iter().enumerate() {
            c.counts[slot] = [v as u32, (v >> 32) as u32];
        }
        c.max_branch_weight = r.max_branch_weight.to_bits();
        c.max_weight_sum = r.max_weight_sum.to_bits();
    }
    c
}

/// A dispatch about to be submitted: its parameters, workgroup counts and pixel-samples.
type Planned = (GpuDispatch, (u32, u32), u64);

/// A submitted dispatch: its submission, pixel-samples, timestamp slot and when it went.
struct InFlight {
    index: wgpu::SubmissionIndex,
    work: u64,
    slot: usize,
    submitted: Instant,
}

/// Bytes one resolved timestamp pair is placed apart (wgpu's resolve alignment).
const TIMESTAMP_STRIDE: u64 = wgpu::QUERY_RESOLVE_BUFFER_ALIGNMENT;

/// GPU timestamps at the start and end of each dispatch, for two dispatches in flight:
/// a query set of two pairs, resolved into one buffer and copied to a readable one each.
struct Timestamps {
    queries: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    readable: [wgpu::Buffer; 2],
    /// Nanoseconds per timestamp tick.
    period: f64,
}

impl Timestamps {
    fn new(gpu: &Gpu) -> Option<Timestamps> {
        if !gpu.timestamps {
            return None;
        }
        let queries = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("dispatch timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: 4,
        });
        let buffer = |label, size, usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let readable = || {
            buffer(
                "dispatch timestamps, readable",
                16,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            )
        };
        Some(Timestamps {
            queries,
            resolved: buffer(
                "dispatch timestamps, resolved",
                2 * TIMESTAMP_STRIDE,
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readable: [readable(), readable()],
            period: gpu.queue.get_timestamp_period() as f64,
        })
    }

    fn writes(&self, slot: usize) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * slot as u32),
            end_of_pass_write_index: Some(2 * slot as u32 + 1),
        }
    }

    fn resolve(&self, encoder: &mut wgpu::CommandEncoder, slot: usize) {
        let first = 2 * slot as u32;
        let offset = slot as u64 * TIMESTAMP_STRIDE;
        encoder.resolve_query_set(&self.queries, first..first + 2, &self.resolved, offset);
        encoder.copy_buffer_to_buffer(&self.resolved, offset, &self.readable[slot], 0, 16);
    }

    /// The seconds between the timestamps of the finished dispatch in `slot`, or `None`
    /// where they cannot be read (the caller uses the wall clock then).
    fn seconds(&self, gpu: &Gpu, slot: usize) -> Option<f64> {
        let buffer = &self.readable[slot];
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        // The dispatch has finished, so this only runs the mapping callback.
        let _ = gpu.device.poll(wgpu::PollType::Poll);
        let ticks = match rx.try_recv() {
            Ok(Ok(())) => slice.get_mapped_range().ok().map(|range| {
                let t: [u64; 2] = bytemuck::pod_read_unaligned(&range);
                t[1].saturating_sub(t[0])
            }),
            _ => None,
        };
        // Unmapping also cancels a mapping that has not happened, so the buffer is free
        // for the next dispatch either way.
        buffer.unmap();
        ticks
            .filter(|&t| t > 0)
            .map(|t| t as f64 * self.period * 1e-9)
    }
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
