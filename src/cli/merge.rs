//! `prism merge`: partial renders (sample shards, tiles) combined into one image.

use super::{progress, write_json};
use prism::render::MergeStats;
use prism::render::checkpoint::Checkpoint;
use prism::report;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct MergeArgs {
    /// The partial renders (`prism render --partial`), in any order.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// The image to write: .png or .exr.
    #[arg(short, long)]
    output: PathBuf,
    /// Write the merged render's statistics as JSON.
    #[arg(long)]
    stats: Option<PathBuf>,
}

pub fn run(args: &MergeArgs) -> anyhow::Result<()> {
    let mut outputs = vec![("-o", args.output.as_path())];
    outputs.extend(args.stats.as_deref().map(|p| ("--stats", p)));
    prism::output::check_outputs(&outputs)?;
    // Reading (and checksumming) large partials is the slow part: the bar counts bytes.
    let sizes: Vec<u64> = args
        .parts
        .iter()
        .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
        .collect();
    let bar = progress::bar("reading partials");
    bar.set_length(sizes.iter().sum::<u64>().max(1));
    let mut loaded = Vec::with_capacity(args.parts.len());
    for (path, size) in args.parts.iter().zip(&sizes) {
        loaded.push(Checkpoint::load(path)?);
        bar.inc(*size);
    }
    bar.finish_and_clear();
    let merged = prism::render::merge::merge(&loaded, &args.parts)?;
    for gap in &merged.gaps {
        report!("warning: {gap}");
    }
    let acc = &merged.accumulation;
    prism::output::write_image(&args.output, acc.width, acc.height, &acc.mean())?;
    report!(
        "merged {} partials into {}: {}x{}, {} rays, estimated RMSE {:.5}",
        args.parts.len(),
        args.output.display(),
        acc.width,
        acc.height,
        acc.rays.total(),
        acc.estimated_rmse
    );
    if let Some(path) = &args.stats {
        write_json(path, &MergeStats::new(&merged, &args.parts))?;
    }
    Ok(())
}
