//! FNV-1a, 64 bit (Fowler, Noll & Vo; L. Noll, <http://www.isthe.com/chongo/tech/comp/fnv/>;
//! IETF draft-eastlake-fnv-21 §2): `h = offset basis; for each byte: h ^= byte; h *= prime`
//! (mod 2⁶⁴). Stable across runs, machines and Rust versions (unlike `std`'s `DefaultHasher`),
//! so it serves as a change detector (journal fingerprints, input-set hashes), for shard
//! membership and for seed mixing. Not a cryptographic hash.

/// The 64-bit FNV offset basis (draft-eastlake-fnv-21 §2.2).
pub const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
/// The 64-bit FNV prime 2⁴⁰ + 2⁸ + 0xb3 (draft-eastlake-fnv-21 §2.1).
pub const PRIME: u64 = 0x0100_0000_01b3;

/// An FNV-1a 64 hasher: [`Fnv64::write`] bytes, then [`Fnv64::finish`].
///
/// ```
/// use luxcheck::numeric::Fnv64;
/// let mut h = Fnv64::new();
/// h.write(b"a");
/// assert_eq!(h.finish(), 0xaf63dc4c8601ec8c); // draft-eastlake-fnv test vector
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv64(u64);

impl Fnv64 {
    /// A hasher at the FNV-1a offset basis.
    pub fn new() -> Self {
        Self(OFFSET_BASIS)
    }

    /// A hasher starting from `state` instead of the offset basis (e.g. the basis XOR a run
    /// seed, to key the hash); `Fnv64::from_state(OFFSET_BASIS)` is [`Fnv64::new`].
    pub fn from_state(state: u64) -> Self {
        Self(state)
    }

    /// Adds bytes.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(PRIME);
        }
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }

    /// FNV-1a 64 of `bytes` in one call.
    pub fn hash(bytes: &[u8]) -> u64 {
        let mut h = Self::new();
        h.write(bytes);
        h.finish()
    }
}

impl Default for Fnv64 {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_64_matches_the_published_test_vectors() {
        // FNV-1a 64 vectors from Noll's reference test suite (test_fnv.c, fnv1a_64_vector)
        // as repeated in draft-eastlake-fnv-21 Appendix C: exact values, no tolerance.
        assert_eq!(Fnv64::new().finish(), 0xcbf29ce484222325);
        assert_eq!(Fnv64::hash(b""), 0xcbf29ce484222325);
        assert_eq!(Fnv64::hash(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(Fnv64::hash(b"foobar"), 0x85944171f73967e8);
        assert_eq!(Fnv64::hash(b"chongo was here!\n"), 0x46810940eff5f915);
    }

    #[test]
    fn writing_in_pieces_equals_writing_at_once() {
        let mut h = Fnv64::new();
        h.write(b"foo");
        h.write(b"bar");
        assert_eq!(h.finish(), Fnv64::hash(b"foobar"));
        assert_eq!(Fnv64::from_state(OFFSET_BASIS), Fnv64::new());
    }
}
