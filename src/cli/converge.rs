//! `prism converge`: error against time for each sampler, against a reference that is
//! rendered (for about a minute by default) when none is given.

use super::{load_scene, open_gpu, progress};
use prism::converge::ConvergeEvent;
use prism::render::{GpuOptions, RenderOptions};
use prism::scene::{MAX_IMAGE_SIDE, RenderSettings, SamplerKind, check_image_side};
use prism::{Error, Prepared, report, say};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct ConvergeArgs {
    /// The scene file.
    scene: PathBuf,
    /// Linear EXR reference; rendered (and saved to DIR/reference.exr) when absent.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Samples per pixel of a rendered reference (sobol, another seed); default: as many
    /// as --reference-seconds allow.
    #[arg(long)]
    reference_spp: Option<u32>,
    /// Seconds a rendered reference takes when --reference-spp is not given.
    #[arg(long, default_value_t = 60.0)]
    reference_seconds: f64,
    /// Comma-separated samplers.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sobol,random,jittered,poisson,adaptive"
    )]
    samplers: Vec<SamplerKind>,
    /// Largest sample count (powers of two from 1).
    #[arg(long, default_value_t = 256)]
    max_spp: u32,
    /// Image width (default: the scene's).
    #[arg(long)]
    width: Option<u32>,
    /// Image height (default: the scene's).
    #[arg(long)]
    height: Option<u32>,
    /// The folder for convergence.csv, convergence.png and a rendered reference.exr.
    #[arg(long, default_value = "convergence")]
    out: PathBuf,
}

/// The most samples a time-limited reference may take.
const REFERENCE_SPP_CAP: u32 = 1 << 16;

/// The reference image and what is known of it.
struct Reference {
    pixels: Vec<[f32; 3]>,
    /// Its own estimated RMSE (unknown for a given file).
    estimated_rmse: Option<f64>,
    /// Seconds per sample per pixel at the study's size, from rendering it.
    seconds_per_spp: Option<f64>,
}

pub fn run(args: &ConvergeArgs, gpu_options: &GpuOptions) -> anyhow::Result<()> {
    if args.max_spp == 0 {
        return Err(Error::Usage("--max-spp must be at least 1".into()).into());
    }
    if args.reference_spp == Some(0) {
        return Err(Error::Usage("--reference-spp must be at least 1".into()).into());
    }
    for (name, side) in [("--width", args.width), ("--height", args.height)] {
        if let Some(side) = side {
            check_image_side(name, side, MAX_IMAGE_SIDE).map_err(Error::Usage)?;
        }
    }
    if !(args.reference_seconds > 0.0 && args.reference_seconds.is_finite()) {
        return Err(Error::Usage(
            "--reference-seconds must be a positive number of seconds".into(),
        )
        .into());
    }
    // The study's folder first: its files are checked before hours of rendering.
    std::fs::create_dir_all(&args.out).map_err(|e| Error::Output {
        path: args.out.clone(),
        message: format!("--out: cannot create the folder: {e}"),
    })?;
    let csv = args.out.join("convergence.csv");
    let plot = args.out.join("convergence.png");
    let reference_out = args.out.join("reference.exr");
    let mut outputs = vec![("--out", csv.as_path()), ("--out", plot.as_path())];
    if args.reference.is_none() {
        outputs.push(("--out", reference_out.as_path()));
    }
    prism::output::check_outputs(&outputs)?;
    let prepared = Prepared::new(load_scene(&args.scene)?);
    let mut base = RenderOptions::from_scene(&prepared.scene);
    base.settings.width = args.width.unwrap_or(base.settings.width);
    base.settings.height = args.height.unwrap_or(base.settings.height);
    base.validate()?;
    let gpu = open_gpu(gpu_options)?;
    let reference = match &args.reference {
        Some(path) => read_reference(path, &base)?,
        None => render_reference(args, &gpu, &prepared, &base, &reference_out)?,
    };
    let spps: Vec<u32> = std::iter::successors(Some(1u32), |s| s.checked_mul(2))
        .take_while(|s| *s <= args.max_spp)
        .collect();
    let rung_count = args.samplers.len() * spps.len();
    let study_spp = args.samplers.len() as u64 * spps.iter().map(|&s| s as u64).sum::<u64>();
    match reference.seconds_per_spp {
        Some(per_spp) => report!(
            "the study: {} samplers × {} rungs (1..{} spp), about {} of rendering plus each sampler's compile",
            args.samplers.len(),
            spps.len(),
            spps.last().unwrap_or(&1),
            duration(per_spp * study_spp as f64)
        ),
        None => report!(
            "the study: {} samplers × {} rungs (1..{} spp), {study_spp} spp in all",
            args.samplers.len(),
            spps.len(),
            spps.last().unwrap_or(&1)
        ),
    }
    // One bar over the whole study, moving with each rung's samples; rows print above it.
    let bar = progress::bar("study");
    bar.set_length(study_spp.max(1));
    let mut rungs_done_spp = 0u64;
    let mut rung = 0usize;
    let rows = prism::converge::converge(
        &gpu,
        &prepared,
        &base,
        &reference.pixels,
        &args.samplers,
        &spps,
        &mut |event| match event {
            ConvergeEvent::Rung {
                sampler,
                spp,
                done,
                total,
            } => {
                bar.set_message(format!(
                    "{sampler} {spp} spp ({} of {rung_count})",
                    rung + 1
                ));
                let share = spp as f64 * done as f64 / total.max(1) as f64;
                bar.set_position(rungs_done_spp + share as u64);
            }
            ConvergeEvent::Row {
                row: r,
                planned_spp,
            } => {
                rung += 1;
                rungs_done_spp += planned_spp as u64;
                bar.set_position(rungs_done_spp);
                bar.suspend(|| {
                    report!(
                        "{:>9} {:>5} spp  {:>8.3} s  RMSE {:.5}  estimated {}",
                        r.sampler,
                        r.spp,
                        r.seconds,
                        r.rmse,
                        estimate(r.estimated_rmse)
                    );
                });
            }
        },
    )?;
    bar.finish_and_clear();
    prism::converge::write_csv(&csv, &rows)?;
    let title = format!(
        "{}: error against time ({}x{})",
        args.scene.display(),
        base.settings.width,
        base.settings.height
    );
    prism::converge::plot(&plot, &rows, &title, reference.estimated_rmse)?;
    say!("| sampler | spp | seconds | RMSE | estimated RMSE | efficiency 1/(MSE·s) |");
    say!("|---|---:|---:|---:|---:|---:|");
    for r in rows.iter().filter(|r| [1, 4, 16, 64, 256].contains(&r.spp)) {
        say!(
            "| {} | {} | {:.3} | {:.5} | {} | {:.3e} |",
            r.sampler,
            r.spp,
            r.seconds,
            r.rmse,
            estimate(r.estimated_rmse),
            r.efficiency
        );
    }
    if let Some(own) = reference.estimated_rmse {
        let smallest = rows.iter().map(|r| r.rmse).fold(f64::INFINITY, f64::min);
        if own > 0.5 * smallest {
            report!(
                "warning: the reference's own estimated RMSE ({own:.5}) is over half the smallest measured RMSE ({smallest:.5}), so the finest rungs read high; a longer reference (--reference-seconds, --reference-spp) or a smaller --max-spp fixes it"
            );
        }
    }
    report!(
        "wrote {}/convergence.csv and convergence.png",
        args.out.display()
    );
    Ok(())
}

fn read_reference(path: &Path, base: &RenderOptions) -> anyhow::Result<Reference> {
    let (w, h, pixels) = prism::output::read_image(path)?;
    if (w, h) != (base.settings.width, base.settings.height) {
        return Err(Error::Usage(format!(
            "{}: the reference is {w}x{h}, the study renders {}x{}",
            path.display(),
            base.settings.width,
            base.settings.height
        ))
        .into());
    }
    Ok(Reference {
        pixels,
        estimated_rmse: None,
        seconds_per_spp: None,
    })
}

/// The reference: sobol with another seed, for --reference-spp samples or for
/// --reference-seconds (the render stops at a whole pass when the time is up).
fn render_reference(
    args: &ConvergeArgs,
    gpu: &prism::render::Gpu,
    prepared: &Prepared,
    base: &RenderOptions,
    out: &Path,
) -> anyhow::Result<Reference> {
    let mut options = RenderOptions {
        settings: RenderSettings {
            sampler: SamplerKind::Sobol,
            seed: base.settings.seed.wrapping_add(0x5eed),
            ..base.settings.clone()
        },
        ..base.clone()
    };
    match args.reference_spp {
        Some(spp) => {
            options.settings.spp = spp;
            report!(
                "rendering the reference: {spp} spp (sobol) at {}x{}",
                base.settings.width,
                base.settings.height
            );
        }
        None => {
            options.settings.spp = REFERENCE_SPP_CAP;
            options.time_limit = Some(args.reference_seconds);
            report!(
                "rendering the reference: sobol at {}x{} for about {} (--reference-seconds; or --reference-spp N)",
                base.settings.width,
                base.settings.height,
                duration(args.reference_seconds)
            );
        }
    }
    let bar = progress::bar("reference");
    let acc = prepared.render(
        gpu,
        &options,
        &mut progress::follow_render(&bar, options.time_limit),
    )?;
    bar.finish_and_clear();
    let pixels = acc.mean();
    prism::output::write_image(out, base.settings.width, base.settings.height, &pixels)?;
    let estimated = acc.estimated_rmse.is_finite().then_some(acc.estimated_rmse);
    report!(
        "wrote {}: {:.0} spp in {:.1} s, estimated RMSE {}",
        out.display(),
        acc.mean_spp(),
        acc.seconds,
        estimated.map_or("unknown".into(), |e| format!("{e:.5}"))
    );
    Ok(Reference {
        pixels,
        estimated_rmse: estimated,
        seconds_per_spp: Some(acc.seconds / acc.mean_spp().max(1.0)),
    })
}

/// An estimated RMSE, or `unknown` where one sample per pixel gives no spread to measure.
fn estimate(rmse: f64) -> String {
    match rmse.is_finite() {
        true => format!("{rmse:.5}"),
        false => "unknown".into(),
    }
}

/// `42 s`, `3.5 min`, `1.2 h`.
fn duration(seconds: f64) -> String {
    if seconds < 1.0 {
        "under 1 s".into()
    } else if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else if seconds < 5400.0 {
        format!("{:.1} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}
