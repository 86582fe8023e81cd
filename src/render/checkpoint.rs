//! Checkpoints and partials: a render's raw accumulation (sums, sums of squares, sample
//! counts, ray counters) saved to disk, with the sample range and image region it covers.
//! A checkpoint continues later (`--resume`); partials from several machines are merged.
//! Because every sample is a pure function of (pixel, sample index, seed) and samples are
//! added in index order, a resumed render is bit-identical to one that never stopped.

use super::counts::RayCounts;
use crate::error::{Error, Result};
use std::path::Path;

/// Format 4 has format 3's layout, but its keys hash the scene's bytes
/// ([`Scene::content_hash`](crate::scene::Scene::content_hash)) where format 3 hashed a
/// printout of the loaded scene: a format-3 file could only fail to match, so it is
/// refused as the older format it is rather than as "another scene".
const MAGIC: &[u8; 8] = b"PRISMCK4";
/// Bytes before the per-pixel data; the last 8 hold the checksum. After the per-pixel data
/// come the settings text's length (u32) and the text.
const HEADER: usize = 136;
/// Where the checksum sits: a CRC-32 of every other byte (header and payload), so one
/// flipped bit anywhere, in a file copied between machines or a shard on a shared disk,
/// is caught on reading instead of merged silently into an image.
const CHECKSUM_AT: usize = 128;

/// What a render's samples depend on, so a checkpoint continues only its own render and a
/// mismatch can say what differs: a hash of the whole (`key`), of the scene alone, and the
/// settings as `name value` fields joined by `|` (size, seed, sampler, filter, depth...).
/// Made by [`RenderOptions::identity`](crate::render::RenderOptions::identity).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderIdentity {
    pub key: u64,
    pub scene_key: u64,
    pub settings: String,
}

impl RenderIdentity {
    /// What differs between the render `self` describes (called `ours`) and `other`'s
    /// (`theirs`): the scene, and each settings field as `seed 1 in ours, seed 2 in theirs`.
    pub fn differences(&self, other: &RenderIdentity, ours: &str, theirs: &str) -> String {
        let mut found = Vec::new();
        if self.scene_key != other.scene_key {
            found.push(format!("the scene differs between {ours} and {theirs}"));
        }
        let a: Vec<&str> = self.settings.split('|').collect();
        let b: Vec<&str> = other.settings.split('|').collect();
        for (x, y) in a.iter().zip(&b) {
            if x != y {
                found.push(format!("{x} in {ours}, {y} in {theirs}"));
            }
        }
        if found.is_empty() && self.key != other.key {
            found.push(format!("the settings differ between {ours} and {theirs}"));
        }
        found.join("; ")
    }
}

/// A saved accumulation and what it belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The scene and every setting that changes the samples (not spp).
    pub identity: RenderIdentity,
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

/// CRC-32 of a checkpoint's bytes, the checksum field itself read as zeros.
fn checksum(bytes: &[u8]) -> u64 {
    let mut hasher = crc32fast::Hasher::new();
    hasher.update(&bytes[..CHECKSUM_AT]);
    hasher.update(&[0; HEADER - CHECKSUM_AT]);
    hasher.update(&bytes[HEADER..]);
    hasher.finalize() as u64
}

impl Checkpoint {
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut bytes = Vec::with_capacity(HEADER + 48 * self.sum.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&self.identity.key.to_le_bytes());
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
        bytes.extend_from_slice(&self.identity.scene_key.to_le_bytes());
        debug_assert_eq!(bytes.len(), CHECKSUM_AT);
        bytes.extend_from_slice(&[0; HEADER - CHECKSUM_AT]);
        bytes.extend_from_slice(bytemuck::cast_slice(&self.sum));
        bytes.extend_from_slice(bytemuck::cast_slice(&self.sum_sq));
        bytes.extend_from_slice(bytemuck::cast_slice(&self.sum_odd));
        bytes.extend_from_slice(&(self.identity.settings.len() as u32).to_le_bytes());
        bytes.extend_from_slice(self.identity.settings.as_bytes());
        let crc = checksum(&bytes);
        bytes[CHECKSUM_AT..CHECKSUM_AT + 8].copy_from_slice(&crc.to_le_bytes());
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
            return Err(bad(&format!(
                "it is format {}, written by an older prism; this one reads format {} (render it again)",
                bytes[7] as char, MAGIC[7] as char
            )));
        }
        if bytes.len() < HEADER || &bytes[..8] != MAGIC {
            return Err(bad("wrong header"));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
        let (width, height) = (u32_at(16), u32_at(20));
        // The sums cover the region (x, y, w, h) only.
        let region = [u32_at(32), u32_at(36), u32_at(40), u32_at(44)];
        let pixels = region[2] as usize * region[3] as usize;
        // Checked: a corrupt header's region may describe more bytes than a usize holds.
        let settings_at = pixels
            .checked_mul(48)
            .map_or(usize::MAX, |b| b.saturating_add(HEADER));
        let settings_len = bytes
            .get(settings_at..settings_at.saturating_add(4))
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize);
        if settings_len.is_none_or(|n| bytes.len() != settings_at + 4 + n) {
            return Err(Error::Asset {
                path: path.to_path_buf(),
                message: format!(
                    "truncated or corrupt: {} bytes, which do not fit the {}x{} region of a {width}x{height} image its header describes",
                    bytes.len(),
                    region[2],
                    region[3]
                ),
            });
        }
        let stored = u64_at(CHECKSUM_AT);
        if checksum(&bytes) != stored {
            return Err(Error::Asset {
                path: path.to_path_buf(),
                message: format!(
                    "corrupt: its checksum is {:#010x} but its {} bytes sum to {:#010x} (damaged in copying or on disk; render it again)",
                    stored,
                    bytes.len(),
                    checksum(&bytes)
                ),
            });
        }
        let settings = String::from_utf8_lossy(&bytes[settings_at + 4..]).into_owned();
        let floats = |from: usize| -> Vec<[f32; 4]> {
            bytemuck::pod_collect_to_vec(&bytes[from..from + 16 * pixels])
        };
        Ok(Checkpoint {
            identity: RenderIdentity {
                key: u64_at(8),
                scene_key: u64_at(120),
                settings,
            },
            width,
            height,
            sample_begin: u32_at(24),
            samples_done: u32_at(28),
            region,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_describing_more_bytes_than_memory_holds_is_refused() {
        let mut bytes = vec![0u8; HEADER + 4];
        bytes[..8].copy_from_slice(MAGIC);
        for at in [40, 44] {
            bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        }
        let path =
            std::env::temp_dir().join(format!("prism-huge-region-{}.ckpt", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        let error = Checkpoint::load(&path).expect_err("refused");
        std::fs::remove_file(&path).ok();
        assert!(
            error.to_string().contains("truncated or corrupt"),
            "{error}"
        );
    }
}
