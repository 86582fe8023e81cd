//! Progressive rendering: the policy over a [`Session`] — passes sized to the measured
//! speed, the stop rules (samples, target error, time limit, interrupt), adaptive rounds
//! and checkpoints; the sums are read back at the end (and for each checkpoint).

use super::aov::{self, Aov, LayerSums};
use super::checkpoint::{Checkpoint, RenderIdentity};
use super::counts::RayCounts;
use super::device::Gpu;
use super::dispatch::DispatchReport;
use super::session::Session;
use super::stop::MIN_ERROR_TARGET;
use crate::error::{Error, Result};
use crate::gpu::GpuScene;
use crate::gpu::flatten::sampling_features;
use crate::gpu::layout::{ADAPTIVE_STEP_DIVISOR, ADAPTIVE_STEP_MIN};
use crate::gpu::{Feature, Features};
use crate::hash::StableHasher;
use crate::scene::{IntegratorKind, MAX_IMAGE_SIDE, PathSampling, SamplerKind, check_image_side};
use crate::scene::{RenderSettings, Scene};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Largest Poisson-disk table; longer renders cycle through it.
pub const POISSON_TABLE_MAX: u32 = 1024;

/// Target duration of one pass: short enough for stop rules and progress to react and for
/// no dispatch to run long on a real GPU, long enough that waiting between passes is cheap.
pub const PASS_SECONDS: f64 = 0.1;

/// What to render and how the run goes. The image's settings are the scene's, changed
/// as the caller asks; the rest is run control, which does not change the samples.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// The image and its sampling: what the render session is made with.
    pub settings: RenderSettings,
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
    /// Side of the square tiles that bound one dispatch's pixels; `None`: the adapter's
    /// (see [`super::dispatch::Tuning`]).
    pub tile_size: Option<u32>,
    /// Seconds each dispatch is sized to run; `None`: the adapter's.
    pub dispatch_seconds: Option<f64>,
    /// The render kernel's workgroup, x by y invocations; `None`: the adapter's.
    pub workgroup: Option<[u32; 2]>,
    /// Use the shader with every feature instead of the scene's specialised one (for
    /// comparison; the image is the same).
    pub full_shader: bool,
    /// Output layers to render beside the beauty; the shader sums only the first-hit
    /// layers named here.
    pub aovs: Vec<Aov>,
}

impl RenderOptions {
    /// The scene's own settings, run to its sample count.
    pub fn from_scene(scene: &Scene) -> RenderOptions {
        RenderOptions::new(scene.render.clone())
    }

    /// `settings`, run to their sample count with no shard, stop rule or checkpoint.
    pub fn new(settings: RenderSettings) -> RenderOptions {
        RenderOptions {
            settings,
            target_error: None,
            time_limit: None,
            first_sample: 0,
            sample_end: None,
            region: None,
            resume: None,
            checkpoint: None,
            checkpoint_seconds: 60.0,
            interrupt: None,
            tile_size: None,
            dispatch_seconds: None,
            workgroup: None,
            full_shader: false,
            aovs: Vec::new(),
        }
    }
}

impl RenderOptions {
    /// The feature set the render's shader is built for.
    pub fn shader_features(&self, scene: &GpuScene) -> Features {
        let shader = if self.full_shader {
            Features::full_for(scene.features)
        } else {
            scene.features.union(sampling_features(
                self.settings.sampler,
                self.settings.filter,
            ))
        };
        // The integrator is the render's (a --integrator may replace the scene's).
        let shader = match self.settings.integrator {
            IntegratorKind::Path => shader.with(Feature::Path),
            IntegratorKind::Whitted => shader.without(Feature::Path),
        };
        shader.union(aov::features(&self.aovs))
    }

    /// Whether checkpoint `c` can continue into this render: same scene and settings,
    /// same tile and first sample, and an spp its sampler can go on to. `identity` is this
    /// render's ([`RenderOptions::identity`]).
    pub fn check_resume(&self, identity: &RenderIdentity, c: &Checkpoint) -> Result<()> {
        let region = self
            .region
            .unwrap_or([0, 0, self.settings.width, self.settings.height]);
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
        if c.spp != self.settings.spp && self.settings.sampler.pattern_depends_on_spp() {
            return Err(Error::Usage(format!(
                "the checkpoint was rendered with {} spp and the {} sampler lays its pattern out for the whole sample count, so it cannot continue to {}; resume with --spp {}, or render with sampler sobol (the default) or random",
                c.spp,
                self.settings.sampler.name(),
                self.settings.spp,
                c.spp
            )));
        }
        Ok(())
    }

    /// Identifies the samples a render takes: the scene and every setting that changes
    /// them (everything but spp, which only extends them, and the sample range).
    /// Checkpoints and partials carry it. The scene's part is its
    /// [`content_hash`](Scene::content_hash), made once as its files were read, with its
    /// camera and render settings as they stand: `--frames` moves the camera and `--bvh`
    /// picks the tree after loading. So a render is keyed by the bytes of its files,
    /// whatever their size, in a few hundred bytes of hashing; a render computes it once
    /// and hands it on ([`Accumulation::identity`]).
    pub fn identity(&self, scene: &Scene) -> RenderIdentity {
        let s = &self.settings;
        let settings = format!(
            "size {}x{}|seed {}|sampler {}|filter {}|max depth {}|min weight {}|adaptive {} {}|ray stack {:?}",
            s.width,
            s.height,
            s.seed,
            s.sampler.name(),
            s.filter.name(),
            s.max_depth,
            s.min_weight,
            s.adaptive_min_spp,
            s.adaptive_threshold,
            s.ray_stack_limit
        ) + match s.integrator {
            // Appended only for path tracing, so Whitted checkpoints keep their keys.
            IntegratorKind::Path => "|integrator path",
            IntegratorKind::Whitted => "",
        } + match s.path_sampling {
            PathSampling::Mis => "",
            PathSampling::Light => "|path sampling light",
            PathSampling::Bsdf => "|path sampling bsdf",
        };
        let mut scene_hash = StableHasher::new();
        scene_hash.write(&scene.content_hash.to_le_bytes());
        scene_hash.write_field(format!("{:?}", scene.camera).as_bytes());
        scene_hash.write_field(format!("{:?}", scene.render).as_bytes());
        let scene_key = scene_hash.finish();
        let mut key = StableHasher::new();
        key.write(&scene_key.to_le_bytes());
        key.write_field(settings.as_bytes());
        RenderIdentity {
            key: key.finish(),
            scene_key,
            settings,
        }
    }

    /// A one-pixel, one-sample copy that compiles and runs the same pipeline without
    /// touching checkpoints or stop rules: some drivers (lavapipe) compile at the first
    /// dispatch, and callers that time rendering do this first.
    pub fn warm_up(&self) -> RenderOptions {
        RenderOptions {
            settings: RenderSettings {
                width: 1,
                height: 1,
                spp: 1,
                ..self.settings.clone()
            },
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

    /// Checks that need the sampler: the grid wants a square sample count.
    pub fn validate(&self) -> Result<()> {
        for (name, side) in [
            ("width", self.settings.width),
            ("height", self.settings.height),
        ] {
            check_image_side(name, side, MAX_IMAGE_SIDE).map_err(Error::Usage)?;
        }
        if self.settings.spp == 0 || self.tile_size == Some(0) {
            return Err(Error::Usage("spp and tile size must be at least 1".into()));
        }
        if let Some(s) = self.dispatch_seconds
            && !(s.is_finite() && s > 0.0)
        {
            return Err(Error::Usage(format!(
                "the dispatch budget must be a positive number of seconds, not {s}"
            )));
        }
        if let Some([x, y]) = self.workgroup
            && (x == 0 || y == 0)
        {
            return Err(Error::Usage(format!(
                "workgroup {x}x{y}: both sides must be at least 1"
            )));
        }
        let end = self.sample_end.unwrap_or(self.settings.spp);
        if self.first_sample >= end || end > self.settings.spp {
            return Err(Error::Usage(format!(
                "the sample range {}..{end} is empty or beyond the render's {} spp",
                self.first_sample, self.settings.spp
            )));
        }
        if let Some([x, y, w, h]) = self.region
            && (w == 0
                || h == 0
                || x as u64 + w as u64 > self.settings.width as u64
                || y as u64 + h as u64 > self.settings.height as u64)
        {
            return Err(Error::Usage(format!(
                "the tile {x},{y},{w},{h} is empty or outside the {}x{} image",
                self.settings.width, self.settings.height
            )));
        }
        crate::scene::check_bounces(
            "max depth",
            self.settings.max_depth,
            self.settings.integrator,
        )
        .map_err(Error::Usage)?;
        if self.settings.sampler == SamplerKind::Grid {
            crate::scene::check_grid_spp(self.settings.spp).map_err(Error::Usage)?;
        }
        if self.settings.sampler.pattern_depends_on_spp()
            && (self.target_error.is_some() || self.time_limit.is_some())
        {
            return Err(Error::Usage(format!(
                "the {} sampler lays its pattern out for exactly spp samples, so a render it stops early is not what it was made for and its error estimate is only an upper bound; use --sampler sobol (the default), adaptive or random with --target-error and --time-limit",
                self.settings.sampler.name()
            )));
        }
        Ok(())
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
    /// The first-hit output layers' sums, those the render was asked for
    /// ([`aov::layer`] makes them images).
    pub layers: LayerSums,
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
    /// How the work was cut into dispatches (a merge's is the default).
    pub dispatch: DispatchReport,
    /// Why the checkpoint (`RenderOptions::checkpoint`) could not be saved, if it could
    /// not: the render goes on and its image is still written; the caller reports this.
    pub checkpoint_error: Option<String>,
    /// The render's scene and settings, which its checkpoints and partials carry.
    pub identity: RenderIdentity,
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
    /// The accumulation as a checkpoint (or partial) of its render.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            identity: self.identity.clone(),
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
/// `identity` is `options.identity(scene)`, computed once by the caller (the CLI checks a
/// resume against it before it opens the device); the render checks a resume against it
/// too and labels its checkpoints and its result with it.
pub fn render(
    gpu: &Gpu,
    scene: &Scene,
    gpu_scene: &GpuScene,
    options: &RenderOptions,
    identity: &RenderIdentity,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Accumulation> {
    options.validate()?;
    if let Some(c) = &options.resume {
        options.check_resume(identity, c)?;
    }
    if options.time_limit.is_some() {
        // Drivers that compile at the first dispatch (lavapipe: seconds for a large kernel
        // on a cold cache) would otherwise spend the time limit compiling.
        warm_up(gpu, scene, gpu_scene, options)?;
    }
    let session = session_for(gpu, scene, gpu_scene, options)?;
    render_in(&session, options, identity, progress)
}

/// Runs a one-pixel, one-sample render through the pipelines `options` use, the estimate
/// kernel included where a target error needs it: some drivers (lavapipe) compile at the
/// first dispatch, and that belongs to setup, not to render time.
pub fn warm_up(
    gpu: &Gpu,
    scene: &Scene,
    gpu_scene: &GpuScene,
    options: &RenderOptions,
) -> Result<()> {
    let warm = RenderOptions {
        target_error: options.target_error.map(|_| f32::INFINITY),
        ..options.warm_up()
    };
    render(
        gpu,
        scene,
        gpu_scene,
        &warm,
        &warm.identity(scene),
        &mut |_, _| {},
    )?;
    Ok(())
}

/// The session `options` render in: the estimate kernel is built only where something
/// decides on it between passes (a target error; the adaptive sampler builds its own).
pub fn session_for<'g>(
    gpu: &'g Gpu,
    scene: &Scene,
    gpu_scene: &GpuScene,
    options: &RenderOptions,
) -> Result<Session<'g>> {
    Session::new(
        gpu,
        scene,
        gpu_scene,
        options,
        options.target_error.is_some(),
    )
}

/// Renders into `session`, made with `options`' settings ([`session_for`]), its film as
/// it stands: new, holding a resumed checkpoint, or restarted for the next frame. The
/// caller has validated `options` and checked a resume.
pub fn render_in(
    session: &Session,
    options: &RenderOptions,
    identity: &RenderIdentity,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Accumulation> {
    let gpu = session.gpu();
    let (w, h) = (options.settings.width, options.settings.height);
    let adaptive = options.settings.sampler == SamplerKind::Adaptive;
    let region = session.region();
    let region_pixels = region[2] as u64 * region[3] as u64;
    let total = options.settings.spp as u64 * region_pixels;
    // Samples are added to each pixel in index order whatever the split into passes, so
    // the pass length can follow the measured speed without changing the image.

    let (mut sample_begin, earlier_seconds) = match &options.resume {
        None => (options.first_sample, 0.0),
        Some(c) => (c.samples_done, c.seconds),
    };
    let start = Instant::now();
    let mut last_save = Instant::now();
    let sequence = options.settings.sampler.is_sequence();
    // The accumulation as it stands on the GPU.
    let snapshot = |samples_done: u32,
                    stopped_by: StopReason,
                    passes: u32,
                    longest_pass: f64,
                    dispatches: u32|
     -> Result<Accumulation> {
        let film = session.read()?;
        Ok(Accumulation {
            width: w,
            height: h,
            estimated_rmse: estimated_rmse(&film.sum, &film.sum_sq, &film.sum_odd, sequence),
            sum: film.sum,
            sum_sq: film.sum_sq,
            sum_odd: film.sum_odd,
            layers: film.layers,
            sequence,
            rays: film.rays,
            seconds: earlier_seconds + start.elapsed().as_secs_f64(),
            dispatches,
            stopped_by,
            passes,
            longest_pass_seconds: longest_pass,
            dispatch: session.dispatch_report(),
            spp: options.settings.spp,
            sample_begin: options.first_sample,
            samples_done,
            region,
            checkpoint_error: None,
            identity: identity.clone(),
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
            .checkpoint()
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
    let sample_end = options.sample_end.unwrap_or(options.settings.spp);
    // Uniform passes: every pixel of the region takes the same samples. The adaptive
    // sampler starts so, up to its minimum sample count, then goes on in rounds below.
    let uniform_end = if adaptive {
        sample_end.min(options.settings.adaptive_min_spp.max(2))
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
        let before = sample_begin as u64 * region_pixels;
        done += session.add_samples(region, sample_begin, sample_count, &mut |d| {
            progress(before + d, total);
        })?;
        passes += 1;
        sample_begin += sample_count;
        // Aim the next pass at PASS_SECONDS, growing at most 4x at a time.
        let pass_seconds = pass_start.elapsed().as_secs_f64();
        longest_pass = longest_pass.max(pass_seconds);
        let per_sample = pass_seconds / sample_count as f64;
        seconds_per_sample = per_sample / region_pixels as f64;
        let wanted = (PASS_SECONDS / per_sample.max(1e-9)).floor() as u64;
        batch = wanted.clamp(1, 4 * sample_count as u64) as u32;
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
            let (estimate, _) = session.estimate()?;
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
    // Adaptive rounds: the estimate kernel lists the pixels whose next sample still pays
    // (shaders/estimate.wgsl), and each takes a quarter more samples from its own count
    // on. The rounds follow from the sample counts alone (never from timing), so the image
    // is the same however fast the device is. `sample_begin` is the most samples a pixel
    // has; a pixel at the sample end is never listed, so the rounds end.
    if adaptive && stopped_by == StopReason::SamplesDone && sample_begin >= uniform_end {
        loop {
            let (estimate, active) = session.estimate()?;
            if options
                .target_error
                .is_some_and(|target| estimate <= target as f64)
            {
                stopped_by = StopReason::TargetError;
                break;
            }
            if active == 0 {
                // Every pixel stopped at a marginal gain that leaves the image above the
                // target error: halve the threshold (a quarter of the gain) and go on.
                let lower = session.adaptive_threshold() / 2.0;
                if options.target_error.is_some()
                    && estimate.is_finite()
                    && lower as f64 >= MIN_ERROR_TARGET
                {
                    session.set_adaptive_threshold(lower);
                    continue;
                }
                break;
            }
            // The most samples a pixel takes this round (the time budget's measure).
            let step = adaptive_step(sample_begin);
            if let Some(limit) = options.time_limit {
                // Stop before a round that would end past the limit.
                let round = seconds_per_sample * active as f64 * step as f64;
                if start.elapsed().as_secs_f64() + round > limit {
                    stopped_by = StopReason::TimeLimit;
                    break;
                }
            }
            let round_start = Instant::now();
            done += session.add_adaptive_round(active, step)?;
            let round_seconds = round_start.elapsed().as_secs_f64();
            longest_pass = longest_pass.max(round_seconds);
            seconds_per_sample = round_seconds / (active as f64 * step as f64);
            passes += 1;
            sample_begin = (sample_begin + step).min(sample_end);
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
        acc.checkpoint_error = match acc.checkpoint().save(path) {
            Ok(()) => None,
            Err(e) => Some(e.to_string()),
        };
    }
    Ok(acc)
}

/// Samples an adaptive round adds to a pixel that has `n`: a quarter more (at least 4, and
/// even, so the two replicates stay balanced), as the shader's `adaptive_round_samples`
/// (shaders/film.wgsl) gives each pixel; the host sizes a round's dispatches by it at the
/// largest count. A round costs at most about a quarter of the render so far.
pub fn adaptive_step(n: u32) -> u32 {
    ((n / ADAPTIVE_STEP_DIVISOR).max(ADAPTIVE_STEP_MIN) + 1) & !1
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
