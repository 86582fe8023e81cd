//! The ray counters a render keeps on the GPU, read back with its film and saved in its
//! checkpoints.

use crate::gpu::layout::{
    COUNT_CAMERA, COUNT_DROPPED, COUNT_NAN, COUNT_PRUNED, COUNT_SECONDARY, COUNT_SHADOW,
    COUNT_SLOTS,
};

/// Rays traced, by kind, samples dropped for being NaN/Inf, and the ray-tree bookkeeping.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RayCounts {
    pub camera: u64,
    pub shadow: u64,
    pub secondary: u64,
    pub nan_samples: u64,
    /// Secondary rays left out because their weight fell below `min_weight`.
    pub pruned_branches: u64,
    /// Secondary rays dropped because the pending-ray stack was full (the lightest goes).
    pub dropped_branches: u64,
    /// Largest weight (channel) of any secondary ray.
    pub max_branch_weight: f32,
    /// Largest sum, over one camera ray, of the weights of its tree's leaves.
    pub max_weight_sum: f32,
    /// The first pixel (x, y; row-major order) with a NaN/Inf sample, to start debugging
    /// from. Not kept in checkpoints; reported on its own in `--stats`.
    #[serde(skip)]
    pub first_nan_pixel: Option<[u32; 2]>,
}

impl RayCounts {
    /// The counts by the shader's counter slots (`COUNT_*` in src/gpu/layout.rs).
    pub fn counts(&self) -> [u64; COUNT_SLOTS] {
        let mut slots = [0; COUNT_SLOTS];
        for (slot, count) in [
            (COUNT_CAMERA, self.camera),
            (COUNT_SHADOW, self.shadow),
            (COUNT_SECONDARY, self.secondary),
            (COUNT_NAN, self.nan_samples),
            (COUNT_PRUNED, self.pruned_branches),
            (COUNT_DROPPED, self.dropped_branches),
        ] {
            slots[slot as usize] = count;
        }
        slots
    }

    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.secondary
    }
}
