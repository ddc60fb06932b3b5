//! The files under every job and command: Parquet maps written and read back ([`parquet`]),
//! outputs staged in a temporary file and renamed into place ([`staged`]), and the SHA-256
//! digests that name a spec and a road file ([`digest`]). Nothing here knows a plan or a job:
//! `plan` and `jobs` both stand on it.

pub mod parquet;
pub mod staged;

/// SHA-256 digests, as hex.
pub mod digest {
    use sha2::{Digest, Sha256};

    /// SHA-256 of a spec's text.
    pub fn spec_sha256(text: &str) -> String {
        spec_sha256_bytes(text.as_bytes())
    }

    /// SHA-256 of bytes (a spec, a road file).
    pub fn spec_sha256_bytes(bytes: &[u8]) -> String {
        let d = Sha256::digest(bytes);
        d.iter().map(|b| format!("{b:02x}")).collect()
    }
}
