//! `prism render`: a scene to an image, a shard or a sequence of frames, with the stop
//! rules, checkpoints and signals a long render needs.

use super::{load_scene, open_gpu, progress, write_json};
use anyhow::Context;
use prism::output::Layer;
use prism::render::aov::Aov;
use prism::render::progressive::{render_in, session_for, warm_up};
use prism::render::{GpuOptions, RenderOptions, RenderPlan, RenderStats, ThisRun};
use prism::scene::{MAX_IMAGE_SIDE, check_image_side};
use prism::{Error, Prepared, report, say};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `A..B` with whole numbers A < B (`--samples`, `--frames`): B is not included.
fn whole_range(text: &str) -> Result<Range<u32>, String> {
    let parsed = text
        .split_once("..")
        .and_then(|(a, b)| Some((a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((a, b)) if a < b => Ok(a..b),
        _ => Err("expected A..B with whole numbers A < B, e.g. 0..64 (B not included)".into()),
    }
}

/// A GPU failure mid-render (a lost device) keeps the last periodic checkpoint: the error
/// says where it is and how to go on from it.
fn with_checkpoint_hint(e: Error, checkpoint: Option<&std::path::Path>) -> Error {
    match (e, checkpoint) {
        (Error::Gpu(message), Some(path)) if path.is_file() => Error::Gpu(format!(
            "{message}. The last checkpoint, {p}, is kept: go on with --resume {p}",
            p = path.display()
        )),
        (e, _) => e,
    }
}

/// `WxH` with whole numbers of at least 1, e.g. 8x8 or 16x4.
fn workgroup(text: &str) -> Result<[u32; 2], String> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(a, b)| Some([a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?]));
    match parsed {
        Some([x, y]) if x > 0 && y > 0 => Ok([x, y]),
        _ => Err("expected WxH with whole numbers of at least 1, e.g. 8x8 or 16x4".into()),
    }
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// The scene file (TOML; docs/scene-format.md).
    scene: PathBuf,
    /// The image to write: .png (8-bit sRGB) or .exr (linear float).
    #[arg(short, long, default_value = "out.png")]
    output: PathBuf,
    /// Image width in pixels (replaces camera.width; the field of view keeps its height).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (replaces camera.height).
    #[arg(long)]
    height: Option<u32>,
    /// Samples per pixel (replaces render.spp; with a stop rule, the cap).
    #[arg(long)]
    spp: Option<u32>,
    /// Random seed (replaces render.seed): the same seed gives the same image.
    #[arg(long)]
    seed: Option<u32>,
    /// Side of the square tiles that bound one dispatch (does not change the image;
    /// default: the adapter's, 256 on a CPU driver, 2048 on a GPU).
    #[arg(long)]
    tile: Option<u32>,
    /// Seconds each dispatch is sized to run, from the measured cost of those before it,
    /// so none trips a GPU watchdog (does not change the image; default: the adapter's,
    /// 0.1 on a CPU driver, 0.05 on a GPU).
    #[arg(long, value_name = "SECONDS")]
    dispatch_budget: Option<f64>,
    /// The render kernel's workgroup, WxH invocations (does not change the image;
    /// default: the adapter's, 8x8 where its subgroups are at most 64 wide).
    #[arg(long, value_name = "WxH", value_parser = workgroup)]
    workgroup: Option<[u32; 2]>,
    /// Write run statistics as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Use the shader with every feature instead of the scene's specialised one.
    #[arg(long)]
    full_shader: bool,
    /// Pixel sampler: sobol (default), center, grid, random, jittered, poisson or adaptive.
    #[arg(long)]
    sampler: Option<prism::scene::SamplerKind>,
    /// The tree the shader walks: binary or wide (replaces the scene's `render.bvh`).
    #[arg(long)]
    bvh: Option<prism::scene::BvhKind>,
    /// How light is carried: whitted (the lecture's rays) or path (path tracing);
    /// replaces the scene's `render.integrator`.
    #[arg(long)]
    integrator: Option<prism::scene::IntegratorKind>,
    /// Adaptive sampler: a pixel with n samples stops once its neighbourhood's estimated
    /// standard error is at most this · √(n / adaptive_min_spp) (default: --target-error
    /// if given, else the scene's).
    #[arg(long)]
    adaptive_threshold: Option<f64>,
    /// Reconstruction filter: box, tent or gaussian.
    #[arg(long)]
    filter: Option<prism::scene::FilterKind>,
    /// Keep adding passes until the estimated RMSE is at most this (--spp is the cap).
    #[arg(long)]
    target_error: Option<f64>,
    /// Keep adding passes until this many seconds have passed (--spp is the cap).
    #[arg(long)]
    time_limit: Option<f64>,
    /// Reflection/refraction bounces (0: no secondary rays).
    #[arg(long)]
    max_depth: Option<u32>,
    /// Save the accumulation here periodically, at the end and on Ctrl-C.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Seconds between checkpoint saves.
    #[arg(long, default_value_t = 60.0)]
    checkpoint_every: f64,
    /// Continue the render saved in this checkpoint (same scene and settings).
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Render only sample indices A..B (a shard; see `prism merge`).
    #[arg(long, value_name = "A..B", value_parser = whole_range)]
    samples: Option<Range<u32>>,
    /// Render only the pixels x, y, width, height (a shard).
    #[arg(long, value_name = "X,Y,W,H", value_delimiter = ',')]
    tile_region: Vec<u32>,
    /// Write the raw accumulation here instead of an image (for `prism merge`).
    #[arg(long)]
    partial: Option<PathBuf>,
    /// Render frames A..B of the scene's camera path; `####` in -o (and --partial,
    /// --stats) becomes the frame number, else `_NNNN` goes before the extension.
    #[arg(long, value_name = "A..B", value_parser = whole_range)]
    frames: Option<Range<u32>>,
    /// Output layers: `--aov albedo,normal,depth` adds them to the -o EXR as layers;
    /// `--aov NAME FILE` writes one to a file of its own. Layers: albedo, normal, depth,
    /// position, primitive, spp, variance (docs/scene-format.md). Put the scene first.
    #[arg(long, num_args = 1..=2, value_names = ["LAYERS", "FILE"])]
    aov: Vec<String>,
    /// Check the scene and options, print the settings the render would use (JSON) and
    /// stop: nothing is rendered or written and no GPU is opened.
    #[arg(long)]
    dry_run: bool,
}

pub fn run(args: &RenderArgs, gpu_options: &GpuOptions) -> anyhow::Result<()> {
    let aovs = AovOutputs::parse(&args.aov)?;
    // Every file this render will write, checked before any work: a render that could
    // only fail at the end is refused at the start. With --frames the first frame's names
    // stand for all (they share folders).
    let first_frame = args.frames.as_ref().map(|r| r.start);
    let named = |p: &Path| match first_frame {
        Some(frame) => frame_path(p, frame),
        None => p.to_path_buf(),
    };
    let mut outputs: Vec<(&str, PathBuf)> = Vec::new();
    match args.partial.as_deref() {
        Some(p) => outputs.push(("--partial", named(p))),
        None => outputs.push(("-o", named(&args.output))),
    }
    outputs.extend(args.stats.as_deref().map(|p| ("--stats", named(p))));
    let aov_options: Vec<String> = aovs
        .own_files
        .iter()
        .map(|(aov, _)| format!("--aov {}", aov.name()))
        .collect();
    for ((_, path), option) in aovs.own_files.iter().zip(&aov_options) {
        outputs.push((option, named(path)));
    }
    outputs.extend(
        args.checkpoint
            .as_deref()
            .map(|p| ("--checkpoint", p.to_path_buf())),
    );
    let outputs: Vec<(&str, &Path)> = outputs.iter().map(|(o, p)| (*o, p.as_path())).collect();
    prism::output::check_outputs(&outputs)?;
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png" | "exr")) {
        return Err(Error::Usage(format!(
            "{}: output must end in .png or .exr",
            args.output.display()
        ))
        .into());
    }
    aovs.check(args, ext.as_deref() == Some("exr"))?;
    for (name, side) in [("--width", args.width), ("--height", args.height)] {
        if let Some(side) = side {
            check_image_side(name, side, MAX_IMAGE_SIDE).map_err(Error::Usage)?;
        }
    }
    for (name, v) in [("--spp", args.spp), ("--tile", args.tile)] {
        if v == Some(0) {
            return Err(Error::Usage(format!("{name} must be at least 1")).into());
        }
    }
    let setup_start = Instant::now();
    let mut scene = load_scene(&args.scene)?;
    if let Some(bvh) = args.bvh {
        scene.render.bvh = bvh;
    }
    let mut prepared = Prepared::new(scene);
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.width = args.width.unwrap_or(options.settings.width);
    options.settings.height = args.height.unwrap_or(options.settings.height);
    options.settings.spp = args.spp.unwrap_or(options.settings.spp);
    options.settings.seed = args.seed.unwrap_or(options.settings.seed);
    options.tile_size = args.tile;
    options.dispatch_seconds = args.dispatch_budget;
    options.workgroup = args.workgroup;
    options.full_shader = args.full_shader;
    options.aovs = aovs.all();
    options.settings.sampler = args.sampler.unwrap_or(options.settings.sampler);
    options.settings.filter = args.filter.unwrap_or(options.settings.filter);
    options.settings.integrator = args.integrator.unwrap_or(options.settings.integrator);
    if let Some(depth) = args.max_depth {
        prism::scene::check_bounces("--max-depth", depth, options.settings.integrator)
            .map_err(Error::Usage)?;
        options.settings.max_depth = depth;
    }
    if let Some(range) = &args.samples {
        options.first_sample = range.start;
        options.sample_end = Some(range.end);
    }
    match *args.tile_region.as_slice() {
        [] => {}
        [x, y, w, h] => options.region = Some([x, y, w, h]),
        _ => {
            return Err(
                Error::Usage("--tile-region takes four numbers: x,y,width,height".into()).into(),
            );
        }
    }
    options.checkpoint = args.checkpoint.clone();
    options.checkpoint_seconds = args.checkpoint_every.max(0.0);
    if let Some(path) = &args.resume {
        options.resume = Some(std::sync::Arc::new(
            prism::render::checkpoint::Checkpoint::load(path)?,
        ));
    }
    // Ctrl-C, SIGTERM (timeout, docker stop, schedulers) and SIGHUP finish the current
    // pass, then save the checkpoint and the image.
    let (interrupt, stop_signal) = install_stop_signals()?;
    options.interrupt = Some(interrupt);
    prism::render::stop::StopRules {
        target_error: args.target_error,
        time_limit: args.time_limit,
        adaptive_threshold: args.adaptive_threshold,
        spp_given: args.spp.is_some(),
    }
    .apply(&mut options)?;
    options.validate()?;
    if let Some(message) = prepared.scene.chain_gain_error(options.settings.max_depth) {
        return Err(Error::Usage(message).into());
    }
    let frames = match &args.frames {
        None => None,
        Some(range) if range.len() > 1 && (args.resume.is_some() || args.checkpoint.is_some()) => {
            return Err(Error::Usage(format!(
                "--frames {}..{}: --checkpoint and --resume keep one image's samples; render the frames one at a time (--frames N..N+1) to checkpoint them",
                range.start, range.end
            ))
            .into());
        }
        Some(range) => {
            let total = prepared.scene.animation.as_ref().map_or(1, |a| a.frames);
            if range.end > total {
                return Err(Error::Usage(format!(
                    "--frames {}..{}: the scene has {total} frames (0..{total})",
                    range.start, range.end
                ))
                .into());
            }
            Some(range.clone())
        }
    };
    // Once per render: here for the resume check before the device opens, then handed to
    // the render (again after each frame's camera and seed below).
    let mut identity = options.identity(&prepared.scene);
    if let (Some(path), Some(checkpoint)) = (&args.resume, &options.resume) {
        options
            .check_resume(&identity, checkpoint)
            .map_err(|e| Error::Usage(format!("--resume {}: {e}", path.display())))?;
    }

    if args.dry_run {
        let plan = RenderPlan::new(
            &prepared,
            &options,
            &args.scene,
            args.partial.as_ref().unwrap_or(&args.output),
            frames.clone(),
        );
        let json = serde_json::to_string_pretty(&plan).expect("a plan serialises");
        say!("{json}");
        return Ok(());
    }
    let gpu = open_gpu(gpu_options)?;
    warm_up(&gpu, &prepared.scene, &prepared.gpu, &options)?;
    // One session for every frame: the scene is uploaded and the film allocated once,
    // each frame restarts it with its camera and seed.
    let mut session = session_for(&gpu, &prepared.scene, &prepared.gpu, &options)?;
    let setup_seconds = setup_start.elapsed().as_secs_f64();

    let base_seed = options.settings.seed;
    for frame in frames.clone().unwrap_or(0..1) {
        let per_frame = |p: Option<&Path>| {
            p.map(|p| {
                if frames.is_some() {
                    frame_path(p, frame)
                } else {
                    p.to_path_buf()
                }
            })
        };
        let output = per_frame(Some(&args.output)).expect("an output path");
        let partial = per_frame(args.partial.as_deref());
        let stats = per_frame(args.stats.as_deref());
        if frames.is_some() {
            prepared.scene.camera = prepared.scene.camera_at(frame);
            // Each frame its own noise, reproducibly.
            options.settings.seed = base_seed.wrapping_add(frame.wrapping_mul(0x9e37_79b9));
            identity = options.identity(&prepared.scene);
            session.restart(&prepared.scene.camera, options.settings.seed)?;
        }
        let bar = progress::bar("render");
        let image = render_in(
            &session,
            &options,
            &identity,
            &mut progress::follow_render(&bar, options.time_limit),
        )
        .map_err(|e| with_checkpoint_hint(e, options.checkpoint.as_deref()))?;
        bar.finish_and_clear();

        let origin = prepared.scene.render_origin;
        let layer = |aov: Aov| {
            prism::render::aov::layer(&image, aov, origin).expect("the render summed the layer")
        };
        let (w, h) = image.film_size();
        match partial.as_deref() {
            Some(path) => image.checkpoint().save(path)?,
            // A tile writes its own pixels (the region's size), an image the whole.
            None if aovs.in_output.is_empty() => {
                prism::output::write_image(output.as_path(), w, h, &image.mean())?;
            }
            None => {
                let mut layers = vec![Layer::beauty(&image.mean())];
                layers.extend(aovs.in_output.iter().map(|&a| layer(a)));
                prism::output::write_exr_layers(output.as_path(), w, h, &layers)?;
            }
        }
        for (aov, path) in &aovs.own_files {
            let path = per_frame(Some(path)).expect("a path");
            if let Some(note) = write_own_file(&path, w, h, layer(*aov))? {
                report!("wrote {}: {note}", path.display());
            }
        }
        let run = ThisRun::new(&image, options.resume.as_deref());
        let frame_label = match &frames {
            Some(range) => format!(
                "frame {frame} ({} of {}): ",
                frame - range.start + 1,
                range.len()
            ),
            None => String::new(),
        };
        let written = partial.as_deref().unwrap_or(output.as_path());
        let (fw, fh) = image.film_size();
        let samples = if options.sample_end.is_some() || options.first_sample > 0 {
            format!(
                "samples {}..{} of {}",
                image.sample_begin, image.samples_done, options.settings.spp
            )
        } else if image.stopped_by != prism::render::StopReason::SamplesDone
            || options.settings.sampler == prism::scene::SamplerKind::Adaptive
        {
            format!(
                "{:.1} spp (at most {})",
                image.mean_spp(),
                options.settings.spp
            )
        } else {
            format!("{} spp", options.settings.spp)
        };
        report!(
            "{frame_label}wrote {}: {fw}x{fh}, {samples}, {:.3} s{}, {:.2} Mrays/s ({} rays), setup {setup_seconds:.3} s, {}",
            written.display(),
            run.seconds,
            if run.earlier_seconds > 0.0 {
                format!(" (+{:.3} s before the resume)", run.earlier_seconds)
            } else {
                String::new()
            },
            run.mrays_per_s(),
            run.rays,
            gpu.adapter_name()
        );
        let estimate = if image.estimated_rmse.is_finite() {
            format!("{:.5}", image.estimated_rmse)
        } else {
            "unknown (a pixel needs 2 samples to estimate its error)".into()
        };
        report!(
            "estimated RMSE {estimate}, mean {:.1} spp; stopped: {}",
            image.mean_spp(),
            image.stopped_by.describe()
        );
        if image.stopped_by == prism::render::StopReason::Interrupted {
            let signal = stop_signal.load(std::sync::atomic::Ordering::Relaxed) as i32;
            report!(
                "interrupted by {} after {} samples per pixel; {} written{}",
                signal_name(signal),
                image.samples_done,
                if partial.is_some() {
                    "partial"
                } else {
                    "image"
                },
                if options.checkpoint.is_some() && image.checkpoint_error.is_none() {
                    ", checkpoint saved (continue with --resume)"
                } else {
                    ""
                }
            );
        }
        if image.rays.nan_samples > 0 {
            let first = image.rays.first_nan_pixel.map_or(String::new(), |[x, y]| {
                format!(" (first at pixel {x}, {y})")
            });
            report!(
                "warning: {} samples were NaN/Inf and left out of the image{first}",
                image.rays.nan_samples
            );
        }
        if let Some(path) = stats.as_deref() {
            let stats = RenderStats::new(
                &prepared,
                &options,
                &image,
                &args.scene,
                &output,
                setup_seconds,
                gpu.adapter_name(),
            );
            write_json(path, &stats)?;
        }
        if let Some(error) = &image.checkpoint_error {
            return Err(Error::Output {
                path: options.checkpoint.clone().unwrap_or_default(),
                message: format!(
                    "the checkpoint could not be saved ({error}); the image was written"
                ),
            }
            .into());
        }
        if image.stopped_by == prism::render::StopReason::Interrupted {
            return Err(
                Interrupted(stop_signal.load(std::sync::atomic::Ordering::Relaxed) as i32).into(),
            );
        }
    }
    Ok(())
}

/// Where `--aov` sends each output layer.
struct AovOutputs {
    /// Layers of the -o EXR, after the beauty.
    in_output: Vec<Aov>,
    /// Layers written to files of their own.
    own_files: Vec<(Aov, PathBuf)>,
}

impl AovOutputs {
    /// `--aov LIST` and `--aov NAME FILE`, each layer once. Clap hands over the values of
    /// every `--aov` in one list; a value with a file extension is the FILE of the name
    /// before it, any other a LIST.
    fn parse(values: &[String]) -> prism::Result<AovOutputs> {
        let usage = |m: String| Error::Usage(format!("--aov: {m}"));
        let mut out = AovOutputs {
            in_output: Vec::new(),
            own_files: Vec::new(),
        };
        let is_file = |v: &String| Path::new(v).extension().is_some();
        let mut groups: Vec<&[String]> = Vec::new();
        let mut i = 0;
        while i < values.len() {
            let len = if values.get(i + 1).is_some_and(is_file) {
                2
            } else {
                1
            };
            groups.push(&values[i..i + len]);
            i += len;
        }
        for group in groups {
            match group {
                [file] if is_file(file) => {
                    return Err(usage(format!(
                        "{file}: expected a layer name before the file (--aov NAME FILE)"
                    )));
                }
                [list] => out.in_output.extend(Aov::parse_list(list).map_err(usage)?),
                [name, file] => {
                    let aov = Aov::parse(name).map_err(usage)?;
                    let path = PathBuf::from(file);
                    let ext = path
                        .extension()
                        .and_then(|e| e.to_str())
                        .map(str::to_ascii_lowercase);
                    match ext.as_deref() {
                        Some("exr") => {}
                        Some("png") if aov.fits_png() => {}
                        Some("png") => {
                            return Err(usage(format!(
                                "{name} {file}: an 8-bit PNG cannot hold the {name} layer; write it as .exr"
                            )));
                        }
                        _ => {
                            return Err(usage(format!(
                                "{name} {file}: the file must end in .exr{} (the scene goes before --aov)",
                                if aov.fits_png() { " or .png" } else { "" }
                            )));
                        }
                    }
                    out.own_files.push((aov, path));
                }
                _ => return Err(usage("expected LAYERS or NAME FILE".into())),
            }
        }
        let all = out.all();
        if let Some(twice) = all
            .iter()
            .find(|a| all.iter().filter(|b| b == a).count() > 1)
        {
            return Err(usage(format!("{} is asked for twice", twice.name())));
        }
        Ok(out)
    }

    /// Every layer asked for.
    fn all(&self) -> Vec<Aov> {
        let own = self.own_files.iter().map(|(a, _)| *a);
        self.in_output.iter().copied().chain(own).collect()
    }

    /// Refuses what cannot be written: layers in a PNG, first-hit layers in a partial or
    /// across a checkpoint (both keep the beauty's sums only).
    fn check(&self, args: &RenderArgs, output_is_exr: bool) -> prism::Result<()> {
        if let Some(a) = self.in_output.first() {
            if args.partial.is_some() {
                return Err(Error::Usage(format!(
                    "--aov {}: a --partial holds sums, not layers; name a file per layer (--aov {} FILE.exr)",
                    a.name(),
                    a.name()
                )));
            }
            if !output_is_exr {
                return Err(Error::Usage(format!(
                    "--aov {}: layers go into the -o image, and {} is not an EXR; use -o NAME.exr, or --aov {} FILE for a file of its own",
                    a.name(),
                    args.output.display(),
                    a.name()
                )));
            }
        }
        let first_hit = self.all().into_iter().find(|a| a.feature().is_some());
        let keeps_sums = [
            ("--partial", args.partial.is_some()),
            ("--checkpoint", args.checkpoint.is_some()),
            ("--resume", args.resume.is_some()),
        ];
        if let (Some(a), Some((option, _))) = (first_hit, keeps_sums.iter().find(|(_, on)| *on)) {
            return Err(Error::Usage(format!(
                "--aov {}: {option} keeps the beauty's sums only, so the {} layer would cover only the last run's samples; render it without {option}",
                a.name(),
                a.name()
            )));
        }
        Ok(())
    }
}

/// Writes `layer` to a file of its own: an EXR whose R, G, B show it (a one-channel layer
/// grey; primitive ids stay one UINT channel), or an 8-bit PNG (albedo as sRGB; spp scaled
/// so the most-sampled pixel is white). Returns a note on how to read a PNG of counts.
fn write_own_file(path: &Path, w: u32, h: u32, layer: Layer) -> prism::Result<Option<String>> {
    use prism::output::Samples;
    let is_exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let planes: Vec<&[f32]> = layer
        .channels
        .iter()
        .filter_map(|c| match &c.samples {
            Samples::F32(v) => Some(v.as_slice()),
            Samples::U32(_) => None,
        })
        .collect();
    if planes.is_empty() {
        let unnamed = Layer {
            name: String::new(),
            ..layer
        };
        prism::output::write_exr_layers(path, w, h, &[unnamed])?;
        return Ok(None);
    }
    let rgb: Vec<[f32; 3]> = (0..w as usize * h as usize)
        .map(|i| match planes.as_slice() {
            [v] => [v[i]; 3],
            [r, g, b] => [r[i], g[i], b[i]],
            _ => unreachable!("output layers have one or three channels"),
        })
        .collect();
    if is_exr || layer.name != Aov::Spp.name() {
        prism::output::write_image(path, w, h, &rgb)?;
        return Ok(None);
    }
    // Stored linearly, so the 8-bit value is proportional to the count.
    let most = rgb.iter().map(|p| p[0]).fold(0.0, f32::max);
    let scale = 1.0 / most.max(1.0);
    let scaled: Vec<[f32; 3]> = rgb
        .iter()
        .map(|p| [prism::output::srgb_to_linear(p[0] * scale); 3])
        .collect();
    prism::output::write_image(path, w, h, &scaled)?;
    Ok(Some(format!(
        "samples per pixel, white = {most} (8-bit value × {:.3} = samples)",
        most / 255.0
    )))
}

/// `out_####.png` → `out_0042.png`; without a `#` run the frame goes before the extension.
fn frame_path(path: &Path, frame: u32) -> PathBuf {
    let text = path.to_string_lossy();
    if let Some(start) = text.find('#') {
        let len = text[start..].chars().take_while(|&c| c == '#').count();
        return PathBuf::from(format!(
            "{}{:0len$}{}",
            &text[..start],
            frame,
            &text[start + len..]
        ));
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}_{frame:04}.{}", ext.to_string_lossy()),
        None => format!("{stem}_{frame:04}"),
    };
    path.with_file_name(name)
}

/// The render was stopped by a signal after saving its work: exit status 128 + the signal
/// (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP), as shells report it.
#[derive(Debug)]
pub struct Interrupted(pub i32);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted by signal {}", self.0)
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        2 => "Ctrl-C (SIGINT)",
        15 => "SIGTERM",
        1 => "SIGHUP",
        _ => "a signal",
    }
}

/// The signals that stop a render the way Ctrl-C does: the flag the render polls between
/// passes, and which signal set it. A second signal while the render is saving exits at
/// once (128 + the signal), for a user who really means it.
fn install_stop_signals() -> anyhow::Result<(
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::sync::Arc<std::sync::atomic::AtomicUsize>,
)> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let which = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(SIGINT as usize));
    #[cfg(unix)]
    let signals = [SIGINT, SIGTERM, signal_hook::consts::SIGHUP];
    #[cfg(not(unix))]
    let signals = [SIGINT, SIGTERM];
    for signal in signals {
        // Registered first, so it sees the flag as the previous signal left it.
        signal_hook::flag::register_conditional_shutdown(signal, 128 + signal, flag.clone())
            .context("installing the signal handlers")?;
        signal_hook::flag::register_usize(signal, which.clone(), signal as usize)
            .context("installing the signal handlers")?;
        signal_hook::flag::register(signal, flag.clone())
            .context("installing the signal handlers")?;
    }
    Ok((flag, which))
}

impl std::error::Error for Interrupted {}
