//! Checkpoints and partials: a render's raw accumulation (sums, sums of squares, sample
//! counts, ray counters) saved to disk, with the sample range and image region it covers.
//! A checkpoint continues later (`--resume`); partials from several machines are merged.
//! Because every sample is a pure function of (pixel, sample index, seed) and samples are
//! added in index order, a resumed render is bit-identical to one that never stopped.

use super::tracer::RayCounts;
use crate::error::{Error, Result};
use std::path::Path;

const MAGIC: &[u8; 8] = b"PRISMCK2";
/// Bytes before the per-pixel data.
const HEADER: usize = 120;

/// A saved accumulation and what it belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Hash of the scene and every setting that changes the samples (not spp).
    pub key: u64,
    pub width: u32,
    pub height: u32,
    /// First sample index this accumulation holds (0 unless it is a `--samples` shard).
    pub sample_begin: u32,
    /// Pixels have had samples `sample_begin..samples_done` (fewer where adaptive stopped).
    pub samples_done: u32,
    /// The pixels covered: x, y, width, height (the whole image unless a `--tile` shard).
    pub region: [u32; 4],
    /// Samples per pixel of the whole render the shards belong to.
    pub spp: u32,
    pub seconds: f64,
    pub rays: RayCounts,
    pub sum: Vec<[f32; 4]>,
    pub sum_sq: Vec<[f32; 4]>,
    pub sum_odd: Vec<[f32; 4]>,
    /// The samples come from a sequence sampler's two replicates (how error is estimated).
    pub sequence: bool,
}

/// FNV-1a: a stable hash (std's hasher may change between releases).
pub fn stable_hash(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

impl Checkpoint {
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut bytes = Vec::with_capacity(HEADER + 48 * self.sum.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&self.key.to_le_bytes());
        for v in [
            self.width,
            self.height,
            self.sample_begin,
            self.samples_done,
        ] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        for v in self.region {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.extend_from_slice(&self.seconds.to_le_bytes());
        let r = &self.rays;
        for v in r.counts() {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.extend_from_slice(&r.max_branch_weight.to_le_bytes());
        bytes.extend_from_slice(&r.max_weight_sum.to_le_bytes());
        bytes.extend_from_slice(&self.spp.to_le_bytes());
        bytes.extend_from_slice(&(self.sequence as u32).to_le_bytes());
        debug_assert_eq!(bytes.len(), HEADER);
        bytes.extend_from_slice(bytemuck::cast_slice(&self.sum));
        bytes.extend_from_slice(bytemuck::cast_slice(&self.sum_sq));
        bytes.extend_from_slice(bytemuck::cast_slice(&self.sum_odd));
        crate::output::write_atomically(path, |tmp| {
            std::fs::write(tmp, &bytes).map_err(|e| Error::io(tmp, e))
        })
    }

    pub fn load(path: &Path) -> Result<Checkpoint> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let bad = |why: &str| Error::Asset {
            path: path.to_path_buf(),
            message: format!("not a prism checkpoint: {why}"),
        };
        if bytes.len() >= 8 && &bytes[..7] == b"PRISMCK" && &bytes[..8] != MAGIC {
            return Err(bad(
                "it was written by an older prism, whose samples this one does not continue",
            ));
        }
        if bytes.len() < HEADER || &bytes[..8] != MAGIC {
            return Err(bad("wrong header"));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
        let (width, height) = (u32_at(16), u32_at(20));
        let pixels = width as usize * height as usize;
        if bytes.len() != HEADER + 48 * pixels {
            return Err(bad(&format!(
                "{} bytes for a {width}x{height} image",
                bytes.len()
            )));
        }
        let floats = |from: usize| -> Vec<[f32; 4]> {
            bytemuck::pod_collect_to_vec(&bytes[from..from + 16 * pixels])
        };
        Ok(Checkpoint {
            key: u64_at(8),
            width,
            height,
            sample_begin: u32_at(24),
            samples_done: u32_at(28),
            region: [u32_at(32), u32_at(36), u32_at(40), u32_at(44)],
            seconds: f64::from_le_bytes(bytes[48..56].try_into().expect("8 bytes")),
            rays: RayCounts {
                camera: u64_at(56),
                shadow: u64_at(64),
                secondary: u64_at(72),
                nan_samples: u64_at(80),
                pruned_branches: u64_at(88),
                dropped_branches: u64_at(96),
                max_branch_weight: f32::from_bits(u32_at(104)),
                max_weight_sum: f32::from_bits(u32_at(108)),
                first_nan_pixel: None,
            },
            spp: u32_at(112),
            sequence: u32_at(116) != 0,
            sum: floats(HEADER),
            sum_sq: floats(HEADER + 16 * pixels),
            sum_odd: floats(HEADER + 32 * pixels),
        })
    }
}
