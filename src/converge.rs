//! Error against run time: renders a scene at increasing sample counts per sampler,
//! measures each image against a reference, and writes the table and a log-log plot.

use crate::error::{Error, Result};
use crate::render::{Gpu, RenderOptions};
use crate::scene::{RenderSettings, SamplerKind};
use crate::{Prepared, metrics};
use std::path::Path;

/// One render of the convergence study.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ConvergeRow {
    pub sampler: &'static str,
    pub spp: u32,
    pub seconds: f64,
    pub rays: u64,
    pub rmse: f64,
    /// mean((x − y)² / (y² + 0.01)): relative MSE with ε = 0.01.
    pub rel_mse: f64,
    /// Peak 1.
    pub psnr: f64,
    pub estimated_rmse: f64,
    /// 1 / (MSE · seconds): higher is better.
    pub efficiency: f64,
}

/// Relative MSE with the customary ε = 0.01 in the denominator.
pub fn rel_mse(a: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(reference)
        .flat_map(|(p, q)| {
            (0..3)
                .map(move |c| (p[c] as f64 - q[c] as f64).powi(2) / ((q[c] as f64).powi(2) + 0.01))
        })
        .sum();
    sum / (3 * a.len().max(1)) as f64
}

/// The adaptive sampler's threshold at the ladder's first step (1 spp); step k uses this
/// over 2^k: a pixel's samples go as 1/threshold (it stops at a marginal gain of
/// threshold² / min spp, shaders/estimate.wgsl), so the mean spp doubles with each step
/// as the other samplers' does.
pub const ADAPTIVE_LADDER_START: f32 = 0.04;

/// How far the study has got, for a progress display.
pub enum ConvergeEvent<'a> {
    /// Within a rung: `done` of `total` sample-pixels rendered.
    Rung {
        sampler: &'static str,
        spp: u32,
        done: u64,
        total: u64,
    },
    /// A rung measured; `planned_spp` is the count it stood for (the adaptive sampler's
    /// row gives the mean it took instead).
    Row {
        row: &'a ConvergeRow,
        planned_spp: u32,
    },
}

/// Renders `prepared` with each sampler at each sample count and measures it (the adaptive
/// sampler at a threshold for each count instead; its row gives the mean spp it took).
pub fn converge(
    gpu: &Gpu,
    prepared: &Prepared,
    base: &RenderOptions,
    reference: &[[f32; 3]],
    samplers: &[SamplerKind],
    spps: &[u32],
    progress: &mut dyn FnMut(ConvergeEvent),
) -> Result<Vec<ConvergeRow>> {
    let mut rows = Vec::new();
    let largest = spps.iter().copied().max().unwrap_or(1);
    for &sampler in samplers {
        for &spp in spps {
            if sampler == SamplerKind::Grid && crate::scene::check_grid_spp(spp).is_err() {
                continue;
            }
            let mut options = RenderOptions {
                settings: RenderSettings {
                    sampler,
                    spp,
                    ..base.settings.clone()
                },
                ..base.clone()
            };
            if sampler == SamplerKind::Adaptive {
                // A ladder of thresholds instead of sample counts, so adaptive spans the
                // same range of errors; the cap leaves room for the pixels that need it.
                options.settings.adaptive_threshold = ADAPTIVE_LADDER_START / spp as f32;
                options.settings.spp = (4 * largest).max(options.settings.adaptive_min_spp);
            }
            // Compile outside the timing: the study measures rendering.
            prepared.render(gpu, &options.warm_up(), &mut |_, _| {})?;
            let acc = prepared.render(gpu, &options, &mut |done, total| {
                progress(ConvergeEvent::Rung {
                    sampler: sampler.name(),
                    spp,
                    done,
                    total,
                });
            })?;
            let image = acc.mean();
            if image.len() != reference.len() {
                return Err(Error::Usage(
                    "the reference image has a different size".into(),
                ));
            }
            let rmse = metrics::rmse(&image, reference);
            let row = ConvergeRow {
                sampler: sampler.name(),
                spp: acc.mean_spp().round() as u32,
                seconds: acc.seconds,
                rays: acc.rays.total(),
                rmse,
                rel_mse: rel_mse(&image, reference),
                psnr: metrics::psnr(&image, reference, 1.0),
                estimated_rmse: acc.estimated_rmse,
                efficiency: 1.0 / (rmse * rmse * acc.seconds),
            };
            progress(ConvergeEvent::Row {
                row: &row,
                planned_spp: spp,
            });
            rows.push(row);
        }
    }
    Ok(rows)
}

/// `convergence.csv`: one line per render.
pub fn write_csv(path: &Path, rows: &[ConvergeRow]) -> Result<()> {
    let mut text =
        String::from("sampler,spp,seconds,rays,rmse,rel_mse,psnr,estimated_rmse,efficiency\n");
    for r in rows {
        text.push_str(&format!(
            "{},{},{:.6},{},{:.8},{:.8},{:.4},{:.8},{:.6e}\n",
            r.sampler,
            r.spp,
            r.seconds,
            r.rays,
            r.rmse,
            r.rel_mse,
            r.psnr,
            r.estimated_rmse,
            r.efficiency
        ));
    }
    crate::output::write_atomically(path, |tmp| {
        std::fs::write(tmp, &text).map_err(|e| Error::io(tmp, e))
    })
}

/// Least-squares slope of log(rmse) against log(x) (x: seconds or spp).
pub fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let cov: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let var: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    cov / var
}

/// A log axis's range: from the power of ten at or below `lo` to the one at or above `hi`,
/// so every axis has labelled decades however little the data span (a range inside one
/// decade would otherwise get one label or none). Widened by a hair so both end decades
/// lie inside the range, where the plotting library labels them.
pub fn decades(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let below = 10f64.powf(lo.log10().floor());
    let above = 10f64.powf(hi.log10().ceil()).max(below * 10.0);
    below * 0.999..above * 1.001
}

/// An axis label with at most 3 significant digits: `0.3`, not `0.30000000000000004`.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    let text = format!("{v:.digits$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// `convergence.png`: RMSE against seconds, log-log, one line per sampler, with a 1/√t
/// slope for comparison and, where known, the reference's own estimated error: the floor
/// below which measured errors say more about the reference than about the sampler.
pub fn plot(
    path: &Path,
    rows: &[ConvergeRow],
    title: &str,
    reference_error: Option<f64>,
) -> Result<()> {
    use plotters::prelude::*;
    let plot_error = |e: &dyn std::fmt::Display| Error::Output {
        path: path.to_path_buf(),
        message: format!("drawing the plot: {e}"),
    };
    // ab_glyph needs the font registered once; a second registration is harmless.
    let _ =
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    let finite: Vec<&ConvergeRow> = rows
        .iter()
        .filter(|r| r.rmse > 0.0 && r.seconds > 0.0)
        .collect();
    if finite.is_empty() {
        return Err(Error::Usage(
            "nothing to plot: no render with a positive error and time".into(),
        ));
    }
    let (t0, t1) = finite.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
        (a.min(r.seconds), b.max(r.seconds))
    });
    let (e0, e1) = finite.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
        (a.min(r.rmse), b.max(r.rmse))
    });
    let reference_error = reference_error.filter(|e| *e > 0.0 && e.is_finite());
    let e0 = reference_error.map_or(e0, |e| e0.min(e));
    let width = 900;
    let height = 600;
    let mut buffer = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(decades(t0, t1).log_scale(), decades(e0, e1).log_scale())
            .map_err(|e| plot_error(&e))?;
        chart
            .configure_mesh()
            .x_desc("render seconds")
            .y_desc("RMSE vs reference")
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_error(&e))?;
        let palette = [RED, BLUE, GREEN, MAGENTA, CYAN, BLACK];
        let mut names: Vec<&str> = finite.iter().map(|r| r.sampler).collect();
        names.dedup();
        for (k, name) in names.iter().enumerate() {
            let colour = palette[k % palette.len()];
            let points: Vec<(f64, f64)> = finite
                .iter()
                .filter(|r| r.sampler == *name)
                .map(|r| (r.seconds, r.rmse))
                .collect();
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                .map_err(|e| plot_error(&e))?
                .label(name.to_string())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(points.iter().map(|p| Circle::new(*p, 3, colour.filled())))
                .map_err(|e| plot_error(&e))?;
        }
        // 1/√t through the first sampler's first point.
        let anchor = finite[0];
        let span = decades(t0, t1);
        let slope: Vec<(f64, f64)> = [span.start, span.end]
            .iter()
            .map(|&t| (t, anchor.rmse * (anchor.seconds / t).sqrt()))
            .collect();
        chart
            .draw_series(LineSeries::new(slope, BLACK.mix(0.4).stroke_width(1)))
            .map_err(|e| plot_error(&e))?
            .label("1/√t")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
        if let Some(floor) = reference_error {
            let dashes = DashedLineSeries::new(
                [(span.start, floor), (span.end, floor)],
                6,
                4,
                BLACK.mix(0.6).stroke_width(1),
            );
            chart
                .draw_series(dashes)
                .map_err(|e| plot_error(&e))?
                .label("reference's own error (estimated)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.6)));
        }
        // Errors fall from the top left to the right: the lower left stays clear.
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.9))
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_error(&e))?;
        root.present().map_err(|e| plot_error(&e))?;
    }
    let img = image::RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| plot_error(&"buffer size"))?;
    crate::output::write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| plot_error(&e))
    })
}

#[cfg(test)]
mod tests {
    use super::{decades, tick_label};

    #[test]
    fn tick_labels_keep_three_significant_digits() {
        assert_eq!(tick_label(0.30000000000000004), "0.3");
        assert_eq!(tick_label(0.06), "0.06");
        assert_eq!(tick_label(0.002), "0.002");
        assert_eq!(tick_label(0.0012345), "0.00123");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(150.0), "150");
        assert_eq!(tick_label(12345.0), "12345");
    }

    #[test]
    fn log_axes_span_whole_decades() {
        // The case: RMSE from 0.002 to 0.06 gets the labels 0.001, 0.01, 0.1.
        let r = decades(0.002, 0.06);
        assert!(
            r.start <= 0.001 && r.start > 0.000998 && r.end >= 0.1 && r.end < 0.1002,
            "{r:?}"
        );
        // Data inside one decade still get a decade of axis.
        let r = decades(0.3, 0.5);
        assert!(
            r.start < 0.1 && r.start > 0.0998 && r.end > 1.0 && r.end < 1.002,
            "{r:?}"
        );
        let r = decades(1.0, 1.0);
        assert!(r.start <= 1.0 && r.end >= 10.0, "{r:?}");
    }
}
