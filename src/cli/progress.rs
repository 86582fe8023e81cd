//! Progress bars for the long commands, on stderr. indicatif hides them when stderr is not a
//! terminal, so logs and pipes get only the summary lines.

use indicatif::{ProgressBar, ProgressStyle};
use std::time::Instant;

/// A bar headed `label` with the elapsed time, the share done and the time left.
pub fn bar(label: &str) -> ProgressBar {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {prefix} [{elapsed_precise}] {wide_bar} {percent:>3}% {msg} eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.to_string());
    bar
}

/// A render's `progress(done, total)` callback moving `bar`: by samples taken, or by time
/// where a time limit ends the render (the sample cap is then rarely reached and says
/// nothing about how far the render has got).
pub fn follow_render(bar: &ProgressBar, time_limit: Option<f64>) -> impl FnMut(u64, u64) + '_ {
    let start = Instant::now();
    move |done, total| match time_limit {
        Some(limit) => {
            bar.set_length((limit * 10.0).ceil() as u64);
            let tenths = (start.elapsed().as_secs_f64() * 10.0) as u64;
            bar.set_position(tenths.min(bar.length().unwrap_or(0)));
        }
        None => {
            bar.set_length(total.max(1));
            bar.set_position(done);
        }
    }
}

/// A benchmark's steps moving `bar`, the current one named beside it.
pub fn follow_steps(bar: &ProgressBar) -> impl FnMut(prism::bench::BenchStep) + '_ {
    |step| {
        bar.set_length(step.total as u64);
        bar.set_position(step.done as u64);
        bar.set_message(step.what.to_string());
    }
}
