//! The stable hash behind the keys checkpoints and partials carry: FNV-1a (64-bit), the
//! same on every machine and every release, which std's hasher does not promise. It guards
//! against mistakes (a partial of another scene, a checkpoint of an edited file), not
//! against anyone forging a file, so a fast non-cryptographic hash is enough.

const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0100_0000_01b3;

/// FNV-1a over everything written to it, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StableHasher(u64);

impl Default for StableHasher {
    fn default() -> Self {
        StableHasher(OFFSET_BASIS)
    }
}

impl StableHasher {
    pub fn new() -> StableHasher {
        StableHasher::default()
    }

    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(PRIME);
        }
    }

    /// One of several fields: its length first, so that the fields `ab`, `c` and `a`, `bc`
    /// hash differently.
    pub fn write_field(&mut self, bytes: &[u8]) {
        self.write(&(bytes.len() as u64).to_le_bytes());
        self.write(bytes);
    }

    pub fn finish(self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::StableHasher;

    /// The published FNV-1a test vectors: the keys must not change between builds.
    #[test]
    fn matches_the_reference_values() {
        let hash = |text: &str| {
            let mut h = StableHasher::new();
            h.write(text.as_bytes());
            h.finish()
        };
        assert_eq!(hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(hash("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(hash("foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn fields_are_delimited() {
        let fields = |parts: &[&str]| {
            let mut h = StableHasher::new();
            for p in parts {
                h.write_field(p.as_bytes());
            }
            h.finish()
        };
        assert_ne!(fields(&["ab", "c"]), fields(&["a", "bc"]));
        assert_eq!(fields(&["ab", "c"]), fields(&["ab", "c"]));
    }
}
