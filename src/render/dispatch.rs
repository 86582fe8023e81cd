//! How the render's work is cut into dispatches, and the per-adapter choices behind it.
//!
//! A GPU driver resets a device whose dispatch runs too long (a display GPU's watchdog:
//! about 2 s on Windows, a few seconds on Linux desktops), and the render on it is lost.
//! So every dispatch is sized from the measured cost of the ones before it to run for
//! about a time budget, whatever the scene and the image size. Samples are added to each
//! pixel in index order however the work is cut, so the cut never changes the image.

use std::cell::Cell;
use std::collections::VecDeque;

/// Launch choices for one adapter: what a render uses unless told otherwise.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Tuning {
    /// Threads of one render workgroup, x by y (pixels of an 8×8 square by default).
    pub render_workgroup: [u32; 2],
    /// Side of the square tile that bounds one dispatch's pixels.
    pub tile_size: u32,
    /// Seconds one dispatch is sized to run.
    pub dispatch_seconds: f64,
}

impl Tuning {
    /// The choices for an adapter of `device_type` whose subgroups hold at most
    /// `subgroup_max_size` invocations.
    ///
    /// - A CPU driver (lavapipe) runs 8 invocations per 256-bit vector and spreads the
    ///   workgroups of a dispatch over its threads: 8×8 workgroups and 256² tiles measured
    ///   as well as any other size (README, Performance), and a 0.1 s dispatch keeps the
    ///   per-dispatch overhead under 1 % with no watchdog to fear.
    /// - A GPU needs far more threads in flight than a 256² tile gives (an H100 keeps about
    ///   270,000 resident), so its tile is the whole image up to 2048², cut into bands only
    ///   where the budget asks; 50 ms stays 40× below the shortest watchdog. The workgroup
    ///   is a whole number of subgroups, at least 64 invocations (two NVIDIA warps, one AMD
    ///   wave64). These GPU values are not yet measured on a GPU: `tools/gpu_check.sh`
    ///   sweeps them.
    pub fn for_adapter(device_type: wgpu::DeviceType, subgroup_max_size: u32) -> Tuning {
        if device_type == wgpu::DeviceType::Cpu {
            return Tuning {
                render_workgroup: [8, 8],
                tile_size: 256,
                dispatch_seconds: 0.1,
            };
        }
        let threads = subgroup_max_size.clamp(64, 256).next_power_of_two();
        let x = if threads >= 256 { 16 } else { 8 };
        Tuning {
            render_workgroup: [x, threads / x],
            tile_size: 2048,
            dispatch_seconds: 0.05,
        }
    }
}

/// How a render's work was cut into dispatches (`--stats`' `dispatch`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct DispatchReport {
    /// Seconds each dispatch was sized to run.
    pub budget_seconds: f64,
    /// The longest measured dispatch.
    pub longest_seconds: f64,
    /// The render kernel's workgroup, x by y invocations.
    pub workgroup: [u32; 2],
    pub tile_size: u32,
    /// "timestamps" (GPU timestamp queries) or "wall clock".
    pub timing: &'static str,
}

/// Pixel-samples the first dispatch takes, before any has been measured: small enough to
/// be quick on the slowest device and scene prism runs (a few ms on lavapipe).
const FIRST_DISPATCH_WORK: u64 = 1 << 14;

/// Each dispatch may take at most this many times the work of the one measured before it,
/// so a cost learned on cheap pixels (sky) cannot size a huge dispatch over costly ones.
const MAX_GROWTH: u64 = 4;

/// The measured cost of a session's dispatches and the work the next one may take.
#[derive(Debug)]
pub struct DispatchClock {
    budget_seconds: f64,
    /// Seconds per pixel-sample: NaN before the first measurement.
    cost: Cell<f64>,
    /// Work of the last measured dispatch.
    last_work: Cell<u64>,
    longest: Cell<f64>,
    measured: Cell<u32>,
}

impl DispatchClock {
    pub fn new(budget_seconds: f64) -> DispatchClock {
        DispatchClock {
            budget_seconds,
            cost: Cell::new(f64::NAN),
            last_work: Cell::new(0),
            longest: Cell::new(0.0),
            measured: Cell::new(0),
        }
    }

    /// Seconds one dispatch is sized to run.
    pub fn budget_seconds(&self) -> f64 {
        self.budget_seconds
    }

    /// Pixel-samples (pixels × samples each) the next dispatch may take: the budget over
    /// the cost per pixel-sample, at most [`MAX_GROWTH`] times the last measured dispatch,
    /// and at least one.
    pub fn allowance(&self) -> u64 {
        let cost = self.cost.get();
        if !cost.is_finite() || cost <= 0.0 {
            return FIRST_DISPATCH_WORK;
        }
        let fit = (self.budget_seconds / cost).floor();
        let grown = self.last_work.get().saturating_mul(MAX_GROWTH);
        (fit.min(u64::MAX as f64) as u64).clamp(1, grown.max(FIRST_DISPATCH_WORK))
    }

    /// Notes that a dispatch of `work` pixel-samples ran for `seconds`. A costlier one
    /// than the estimate counts at once; a cheaper one moves it halfway (in the log), so
    /// one dispatch over empty sky does not size the next, over glass, many times too big.
    pub fn record(&self, work: u64, seconds: f64) {
        if work == 0 || !seconds.is_finite() || seconds < 0.0 {
            return;
        }
        let measured = seconds.max(1e-9) / work as f64;
        let old = self.cost.get();
        self.cost.set(if !old.is_finite() || measured >= old {
            measured
        } else {
            (old * measured).sqrt()
        });
        self.last_work.set(work);
        self.longest.set(self.longest.get().max(seconds));
        self.measured.set(self.measured.get() + 1);
    }

    /// Whether any dispatch has been measured.
    pub fn is_measured(&self) -> bool {
        self.measured.get() > 0
    }

    /// Dispatches measured so far.
    pub fn measured(&self) -> u32 {
        self.measured.get()
    }

    /// The longest dispatch measured so far, in seconds.
    pub fn longest_seconds(&self) -> f64 {
        self.longest.get()
    }
}

/// What is left of a pass that adds samples `begin..end` to every pixel of an area: a
/// queue of rectangles, each with the next sample its pixels take. It starts with the
/// area's tiles; a rectangle one sample of which is more than a dispatch's allowance is
/// cut into a band of the rows that fit and the rest, so however the allowance changes
/// from one dispatch to the next, every pixel takes its samples in index order.
#[derive(Debug, Clone)]
pub struct PassCursor {
    pending: VecDeque<DispatchWork>,
    end: u32,
}

/// One dispatch's share of a pass: a rectangle of pixels (x, y, width, height) and the
/// samples each takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DispatchWork {
    pub rect: [u32; 4],
    pub sample_begin: u32,
    pub sample_count: u32,
}

impl DispatchWork {
    /// Pixel-samples it adds.
    pub fn work(&self) -> u64 {
        self.rect[2] as u64 * self.rect[3] as u64 * self.sample_count as u64
    }
}

impl PassCursor {
    /// Samples `begin..begin + count` over `area` (x, y, width, height) in tiles of `tile`.
    pub fn new(area: [u32; 4], tile: u32, begin: u32, count: u32) -> PassCursor {
        let [ax, ay, aw, ah] = area;
        let tile = tile.max(1);
        let pending = if count == 0 {
            VecDeque::new()
        } else {
            (0..ah.div_ceil(tile))
                .flat_map(|ty| {
                    (0..aw.div_ceil(tile)).map(move |tx| {
                        let (x, y) = (ax + tx * tile, ay + ty * tile);
                        DispatchWork {
                            rect: [x, y, tile.min(ax + aw - x), tile.min(ay + ah - y)],
                            sample_begin: begin,
                            sample_count: 0,
                        }
                    })
                })
                .collect()
        };
        PassCursor {
            pending,
            end: begin + count,
        }
    }

    /// The next dispatch, taking at most `allowance` pixel-samples where one row of one
    /// sample fits in it (a row of a tile is the least a dispatch takes); `None` when the
    /// pass is done.
    pub fn next(&mut self, allowance: u64) -> Option<DispatchWork> {
        let front = self.pending.front_mut()?;
        let [x, y, w, h] = front.rect;
        let rows = (allowance / w as u64).clamp(1, h as u64) as u32;
        if rows < h {
            front.rect[3] = rows;
            let rest = DispatchWork {
                rect: [x, y + rows, w, h - rows],
                ..*front
            };
            self.pending.insert(1, rest);
        }
        let front = self.pending.front_mut()?;
        let pixels = w as u64 * rows as u64;
        let left = self.end - front.sample_begin;
        let samples = (allowance / pixels).clamp(1, left as u64) as u32;
        let work = DispatchWork {
            sample_count: samples,
            ..*front
        };
        front.sample_begin += samples;
        if front.sample_begin == self.end {
            self.pending.pop_front();
        }
        Some(work)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pixel of the area, in each dispatch order, gets exactly the samples
    /// begin..begin+count, in index order.
    fn check_cover(area: [u32; 4], tile: u32, begin: u32, count: u32, allowances: &[u64]) {
        let [ax, ay, aw, ah] = area;
        let mut next_sample = vec![begin; (aw * ah) as usize];
        let mut cursor = PassCursor::new(area, tile, begin, count);
        let mut k = 0;
        while let Some(d) = cursor.next(allowances[k % allowances.len()]) {
            let allowance = allowances[k % allowances.len()];
            let [x, y, w, h] = d.rect;
            assert!(w <= tile && h <= tile && d.sample_count >= 1);
            assert!(
                d.work() <= allowance.max(w as u64),
                "dispatch {d:?} over allowance {allowance}"
            );
            for py in y..y + h {
                for px in x..x + w {
                    let i = ((py - ay) * aw + (px - ax)) as usize;
                    assert_eq!(
                        next_sample[i], d.sample_begin,
                        "pixel {px},{py} out of order"
                    );
                    next_sample[i] += d.sample_count;
                }
            }
            k += 1;
        }
        assert!(next_sample.iter().all(|&s| s == begin + count));
    }

    #[test]
    fn a_pass_covers_every_pixel_with_its_samples_in_order() {
        check_cover([0, 0, 100, 70], 32, 0, 5, &[u64::MAX]);
        check_cover([3, 5, 100, 70], 32, 7, 5, &[1]);
        check_cover([0, 0, 100, 70], 256, 2, 9, &[150, 10_000, 3, 77_777]);
        check_cover([10, 0, 257, 3], 64, 0, 1, &[64, 65, 1000]);
        check_cover([0, 0, 1, 1], 256, 0, 1000, &[1, 300]);
    }

    #[test]
    fn a_tiny_allowance_gives_one_row_of_one_sample() {
        let mut cursor = PassCursor::new([0, 0, 40, 3], 256, 0, 2);
        let d = cursor.next(1).unwrap();
        assert_eq!(d.rect, [0, 0, 40, 1]);
        assert_eq!(d.sample_count, 1);
    }

    #[test]
    fn the_allowance_follows_the_budget_and_grows_at_most_fourfold() {
        let clock = DispatchClock::new(0.5);
        assert_eq!(clock.allowance(), FIRST_DISPATCH_WORK);
        // 1 µs per pixel-sample: 500,000 fit the budget, but at most 4× the last dispatch.
        clock.record(FIRST_DISPATCH_WORK, FIRST_DISPATCH_WORK as f64 * 1e-6);
        assert_eq!(clock.allowance(), 4 * FIRST_DISPATCH_WORK);
        clock.record(200_000, 0.2);
        assert!(clock.allowance().abs_diff(500_000) <= 1);
        // A dearer dispatch counts at once: 10 µs each.
        clock.record(50_000, 0.5);
        // (Within one: the cost is held in binary floating point.)
        assert!(clock.allowance().abs_diff(50_000) <= 1);
        assert_eq!(clock.longest_seconds(), 0.5);
        // A cheaper one (1 µs) moves the cost halfway in the log: √(10·1) µs.
        clock.record(50_000, 0.05);
        let expected = (0.5 / (1e-5f64 * 1e-6).sqrt()).floor() as u64;
        assert!(clock.allowance().abs_diff(expected) <= 1);
        assert_eq!(clock.measured(), 4);
    }

    #[test]
    fn gpus_get_whole_subgroups_and_cpus_the_measured_choice() {
        let cpu = Tuning::for_adapter(wgpu::DeviceType::Cpu, 8);
        assert_eq!(cpu.render_workgroup, [8, 8]);
        assert_eq!(cpu.tile_size, 256);
        for (subgroup, threads) in [(4, 64), (32, 64), (64, 64), (128, 128), (256, 256)] {
            let t = Tuning::for_adapter(wgpu::DeviceType::DiscreteGpu, subgroup);
            let [x, y] = t.render_workgroup;
            assert_eq!(x * y, threads, "subgroup {subgroup}");
            assert_eq!((x * y) % subgroup.min(threads), 0);
            assert!(t.dispatch_seconds <= 0.05);
        }
    }
}
