//! FNV-1a fingerprints as 16 hex digits: of a recording, of a model file,
//! of a run's record lines (continued line by line from the checkpoint's),
//! and of the golden outputs the command's tests compare. A fingerprint
//! tells files apart; it is no cryptographic hash.
//!
//! ```
//! use phasemp_experiment::digest::{Fnv, continue_digest, digest};
//! assert_eq!(digest(b""), "cbf29ce484222325");
//! assert_eq!(continue_digest(&digest(b"ab"), b"cd"), digest(b"abcd"));
//! let mut h = Fnv::new();
//! h.eat(b"ab");
//! h.eat(b"cd");
//! assert_eq!(h.hex(), digest(b"abcd"));
//! ```

use std::path::Path;

/// FNV-1a's 64-bit offset basis: the digest of no bytes.
const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a's 64-bit prime.
const PRIME: u64 = 0x0100_0000_01b3;

/// A running FNV-1a digest, fed bytes in pieces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv(u64);

impl Fnv {
    /// The digest of no bytes.
    pub fn new() -> Self {
        Self(OFFSET)
    }

    /// Continued over `bytes`.
    pub fn eat(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ *b as u64).wrapping_mul(PRIME);
        }
    }

    /// As 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

impl Default for Fnv {
    fn default() -> Self {
        Self::new()
    }
}

/// The digest of `bytes`.
pub fn digest(bytes: &[u8]) -> String {
    continue_digest(&Fnv::new().hex(), bytes)
}

/// The digest `hex` continued over `bytes`: the digest of what `hex` was
/// the digest of, then `bytes`. A `hex` that is not 16 hex digits starts
/// from no bytes, so the result matches no saved digest and the caller's
/// comparison fails.
pub fn continue_digest(hex: &str, bytes: &[u8]) -> String {
    let mut h = Fnv(u64::from_str_radix(hex, 16).unwrap_or(OFFSET));
    h.eat(bytes);
    h.hex()
}

/// The digest of the file at `path`'s bytes (a regular file of at most
/// [`crate::input::TEXT_LIMIT`] bytes).
pub fn file_digest(path: &Path) -> std::io::Result<String> {
    Ok(digest(&crate::input::read_regular(path, crate::input::TEXT_LIMIT)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_digests_are_fnv_1a_of_the_published_test_vectors() {
        // From the FNV reference (isthe.com/chongo/tech/comp/fnv), 64-bit FNV-1a.
        assert_eq!(digest(b""), "cbf29ce484222325");
        assert_eq!(digest(b"a"), "af63dc4c8601ec8c");
        assert_eq!(digest(b"foobar"), "85944171f73967e8");
        assert_ne!(digest(b"a"), digest(b"b"));
    }

    #[test]
    fn a_digest_continues_over_pieces_and_a_bad_state_restarts() {
        assert_eq!(continue_digest(&digest(b"foo"), b"bar"), digest(b"foobar"));
        assert_eq!(continue_digest("not hex", b"foobar"), digest(b"foobar"));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        std::fs::write(&path, b"foobar").unwrap();
        assert_eq!(file_digest(&path).unwrap(), digest(b"foobar"));
        assert!(file_digest(&dir.path().join("missing")).is_err());
    }
}
