//! The two small hashes the project uses: FNV-1a for identities (a teaching signal in a KB's
//! provenance, the data a checkpoint is of) and the SplitMix64 finaliser for deriving unrelated
//! seeds from related ones.

/// FNV-1a (64-bit), fed piece by piece.
#[derive(Debug, Clone, Copy)]
pub struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Fnv1a64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a64 {
    pub fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// The hash.
    pub fn finish(&self) -> u64 {
        self.0
    }

    /// The hash as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// The golden-ratio increment SplitMix64 adds between draws.
pub const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's finaliser: nearby inputs give unrelated outputs.
pub fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
/// The digest part files and checkpoints carry: FNV-1a 64 (hex) of a JSON document as
/// serde_json writes it, without its field `skip` (the digest itself), so that the writer and a
/// reader of the parsed file compute it alike.
pub fn json_digest_without(document: &serde_json::Value, skip: &str) -> String {
    let mut v = document.clone();
    if let Some(o) = v.as_object_mut() {
        o.remove(skip);
    }
    let mut h = Fnv1a64::default();
    h.write(v.to_string().as_bytes());
    h.hex()
}
