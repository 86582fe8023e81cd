//! Merging partial renders: shards of sample ranges and image regions, from one machine or
//! many, summed into one accumulation. Disjoint regions with the full sample range merge
//! bit-identically to the single render; sample-range shards give the same sums up to float
//! summation order (each shard's samples are summed first, then the shards are added).

use super::checkpoint::Checkpoint;
use super::counts::RayCounts;
use super::progressive::{Accumulation, StopReason, estimated_rmse};
use crate::error::{Error, Result};
use std::path::PathBuf;

/// The merged accumulation and what it lacks.
pub struct Merged {
    pub accumulation: Accumulation,
    /// The sample range the merge is complete for, `0..samples`.
    pub samples: u32,
    /// One line per kind of pixel whose samples are incomplete.
    pub gaps: Vec<String>,
}

fn overlap(a: (u32, u32), b: (u32, u32)) -> bool {
    a.0 < b.1 && b.0 < a.1
}

/// Combines `parts` (named by `names` in messages). Refuses parts of other scenes or
/// settings and overlapping parts; reports pixels whose samples have gaps.
pub fn merge(parts: &[Checkpoint], names: &[PathBuf]) -> Result<Merged> {
    let first = parts
        .first()
        .ok_or_else(|| Error::Usage("nothing to merge".into()))?;
    let name = |i: usize| {
        names
            .get(i)
            .map_or_else(|| format!("part {i}"), |p| p.display().to_string())
    };
    for (i, p) in parts.iter().enumerate() {
        if p.identity.key != first.identity.key || p.spp != first.spp {
            let mut what = first.identity.differences(&p.identity, &name(0), &name(i));
            if p.spp != first.spp {
                what = format!(
                    "spp {} in {}, {} in {}; {what}",
                    first.spp,
                    name(0),
                    p.spp,
                    name(i)
                );
            }
            return Err(Error::Usage(format!(
                "{} comes from another render than {} (scene and settings must match): {}",
                name(i),
                name(0),
                what.trim_end_matches("; ")
            )));
        }
    }
    for i in 0..parts.len() {
        for j in 0..i {
            let (a, b) = (&parts[i], &parts[j]);
            let [ax, ay, aw, ah] = a.region;
            let [bx, by, bw, bh] = b.region;
            if overlap((ax, ax + aw), (bx, bx + bw))
                && overlap((ay, ay + ah), (by, by + bh))
                && overlap(
                    (a.sample_begin, a.samples_done),
                    (b.sample_begin, b.samples_done),
                )
            {
                return Err(Error::Usage(format!(
                    "{} and {} overlap: both hold samples {}..{} of some pixels",
                    name(j),
                    name(i),
                    a.sample_begin.max(b.sample_begin),
                    a.samples_done.min(b.samples_done)
                )));
            }
        }
    }
    let (w, h) = (first.width as usize, first.height as usize);
    let mut sum = vec![[0f32; 4]; w * h];
    let mut sum_sq = vec![[0f32; 4]; w * h];
    let mut sum_odd = vec![[0f32; 4]; w * h];
    let mut covered = vec![0u64; w * h];
    let mut rays = RayCounts::default();
    let mut seconds = 0.0;
    // Add the parts in sample order so the sums match a sequential render where they can.
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| parts[i].sample_begin);
    for &i in &order {
        let p = &parts[i];
        let [x0, y0, rw, rh] = p.region;
        for y in y0 as usize..(y0 + rh) as usize {
            for x in x0 as usize..(x0 + rw) as usize {
                let k = y * w + x;
                // A part's sums cover its region only.
                let j = (y - y0 as usize) * rw as usize + x - x0 as usize;
                for c in 0..4 {
                    sum[k][c] += p.sum[j][c];
                    sum_sq[k][c] += p.sum_sq[j][c];
                    sum_odd[k][c] += p.sum_odd[j][c];
                }
                covered[k] += (p.samples_done - p.sample_begin) as u64;
            }
        }
        let r = &p.rays;
        rays.camera += r.camera;
        rays.shadow += r.shadow;
        rays.secondary += r.secondary;
        rays.nan_samples += r.nan_samples;
        rays.pruned_branches += r.pruned_branches;
        rays.dropped_branches += r.dropped_branches;
        rays.max_branch_weight = rays.max_branch_weight.max(r.max_branch_weight);
        rays.max_weight_sum = rays.max_weight_sum.max(r.max_weight_sum);
        seconds += p.seconds;
    }
    let samples = first.spp;
    let short = covered.iter().filter(|&&c| c < samples as u64).count();
    let mut gaps = Vec::new();
    if short > 0 {
        let least = covered.iter().min().copied().unwrap_or(0);
        gaps.push(format!(
            "gaps: {short} of {} pixels have fewer than the render's {samples} samples (fewest: {least}); the image is the mean of what was rendered",
            w * h
        ));
    }
    Ok(Merged {
        accumulation: Accumulation {
            width: first.width,
            height: first.height,
            estimated_rmse: estimated_rmse(&sum, &sum_sq, &sum_odd, first.sequence),
            sum,
            sum_sq,
            sum_odd,
            // Partials hold the beauty's sums only.
            layers: Default::default(),
            sequence: first.sequence,
            rays,
            seconds,
            dispatches: 0,
            stopped_by: StopReason::SamplesDone,
            passes: 0,
            longest_pass_seconds: 0.0,
            dispatch: Default::default(),
            spp: samples,
            sample_begin: 0,
            samples_done: samples,
            region: [0, 0, first.width, first.height],
            checkpoint_error: None,
            identity: first.identity.clone(),
        },
        samples,
        gaps,
    })
}
