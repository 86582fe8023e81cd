//! The ray counters a render keeps on the GPU, read back with its film and saved in its
//! checkpoints.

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
    /// The six counts in the order of the shader's counter slots.
    pub fn counts(&self) -> [u64; 6] {
        [
            self.camera,
            self.shadow,
            self.secondary,
            self.nan_samples,
            self.pruned_branches,
            self.dropped_branches,
        ]
    }

    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.secondary
    }
}
