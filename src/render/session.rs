//! A render session: what one render needs on the device (its pipelines, the scene's
//! buffers, the film and the bind groups over them) made once. Passes add samples on the
//! GPU; the film stays there and is read back only when asked. `render()`, the preview
//! and everything built on them drive a session.

use super::aov::LayerSums;
use super::buffers::{SceneBuffers, bind_group, read_back, storage};
use super::checkpoint::Checkpoint;
use super::counts::RayCounts;
use super::device::Gpu;
use super::progressive::{POISSON_TABLE_MAX, RenderOptions, SAMPLES_PER_DISPATCH};
use crate::error::{Error, Result};
use crate::gpu::Features;
use crate::gpu::GpuScene;
use crate::gpu::bindings::FRAME_GROUP;
use crate::gpu::flatten::{frame_info, scene_info};
use crate::gpu::layout::{
    COUNT_CAMERA, COUNT_DROPPED, COUNT_NAN, COUNT_PRUNED, COUNT_SECONDARY, COUNT_SHADOW,
    GpuCounters, GpuDispatch,
};
use crate::scene::{Camera, RenderSettings, SamplerKind, Scene};
use crate::shader::Kernel;
use bytemuck::Zeroable;
use std::sync::Arc;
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
    film_params: GpuDispatch,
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
    _scene_info: wgpu::Buffer,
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
        let pipeline = gpu.pipeline(shader_features, Kernel::Render)?;
        let adaptive = options.settings.sampler == SamplerKind::Adaptive;
        let estimator = if adaptive || estimate {
            Some(gpu.pipeline(shader_features, Kernel::Estimate)?)
        } else {
            None
        };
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
            tile: options.tile_size.min(w.max(h)),
            film_params,
        })
    }

    /// The device the session renders on.
    pub fn gpu(&self) -> &'g Gpu {
        self.gpu
    }

    /// The pixels the film holds: x, y, width, height in the image.
    pub fn region(&self) -> [u32; 4] {
        self.region
    }

    /// The most samples one dispatch of a whole tile may take (at most `spp`).
    pub fn max_batch(&self, spp: u32) -> u32 {
        let tile_pixels = self.tile as u64 * self.tile as u64;
        (SAMPLES_PER_DISPATCH / tile_pixels).clamp(1, spp as u64) as u32
    }

    /// Adds samples `begin..begin + count` to the pixels of `area` (x, y, width, height,
    /// inside the film's region), tile by tile, keeping one dispatch queued behind the
    /// running one so the device never idles; `after(done)` is called as each completes
    /// with the pixel-samples finished so far in this call. Returns, when all are done,
    /// the dispatches it took.
    pub fn add_samples(
        &self,
        area: [u32; 4],
        begin: u32,
        count: u32,
        after: &mut dyn FnMut(u64),
    ) -> Result<u32> {
        let [ax, ay, aw, ah] = area;
        let tile = self.tile;
        let tiles: Vec<(u32, u32)> = (0..ah.div_ceil(tile))
            .flat_map(|ty| (0..aw.div_ceil(tile)).map(move |tx| (ax + tx * tile, ay + ty * tile)))
            .collect();
        // Each submission with the pixel-samples done once it has finished.
        let mut previous: Option<(wgpu::SubmissionIndex, u64)> = None;
        let mut submitted = 0u64;
        for &(x, y) in &tiles {
            let size = [tile.min(ax + aw - x), tile.min(ay + ah - y)];
            let params = GpuDispatch {
                tile_origin: [x, y],
                tile_size: size,
                sample_begin: begin,
                sample_count: count,
                ..self.film_params
            };
            let index = self.submit(params, (size[0].div_ceil(8), size[1].div_ceil(8)));
            submitted += size[0] as u64 * size[1] as u64 * count as u64;
            if let Some((prev, done)) = previous.replace((index, submitted)) {
                wait(self.gpu, Some(prev))?;
                after(done);
            }
        }
        wait(self.gpu, None)?;
        after(submitted);
        Ok(tiles.len() as u32)
    }

    /// One adaptive round: each of the first `active` pixels of the list the last
    /// [`Session::estimate`] made takes `step` more samples from its own count on.
    /// Returns the dispatches it took.
    pub fn add_adaptive_round(&self, active: u32, step: u32) -> Result<u32> {
        let chunk = ((SAMPLES_PER_DISPATCH / step as u64).max(64) as u32).min(active);
        let mut list_begin = 0;
        let mut dispatches = 0;
        let mut previous: Option<wgpu::SubmissionIndex> = None;
        while list_begin < active {
            let list_count = chunk.min(active - list_begin);
            let params = GpuDispatch {
                sample_count: step,
                list_begin,
                list_count,
                ..self.film_params
            };
            let index = self.submit(params, (list_count.div_ceil(64), 1));
            dispatches += 1;
            list_begin += list_count;
            if let Some(prev) = previous.replace(index) {
                wait(self.gpu, Some(prev))?;
            }
        }
        wait(self.gpu, None)?;
        Ok(dispatches)
    }

    fn submit(&self, params: GpuDispatch, groups: (u32, u32)) -> wgpu::SubmissionIndex {
        let gpu = self.gpu;
        gpu.queue
            .write_buffer(&self.film.dispatch, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.film.bind0, &[]);
            pass.set_bind_group(1, &self.scene_bind, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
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
        let groups = (rw.div_ceil(8), rh.div_ceil(8));
        let params = GpuDispatch {
            tile_origin: [rx, ry],
            tile_size: [rw, rh],
            ..self.film_params
        };
        gpu.queue
            .write_buffer(&self.film.dispatch, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        if let Some(c) = &self.film.active_count {
            encoder.clear_buffer(c, 0, None);
        }
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(estimator);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
        }
        // The count goes into the last entry of the partials, so one readback has both.
        let group_count = (groups.0 * groups.1) as u64;
        if let Some(c) = &self.film.active_count {
            encoder.copy_buffer_to_buffer(c, 0, &self.film.partials, group_count * 8, 4);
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
        let estimate = if known > 0.0 {
            (total / known).sqrt()
        } else {
            f64::NAN
        };
        Ok((estimate, active))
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
        Ok(())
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
        let info_buf = constants(
            "scene info",
            bytemuck::bytes_of(&scene_info(scene, gpu_scene, settings)),
            wgpu::BufferUsages::empty(),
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
            _scene_info: info_buf,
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
