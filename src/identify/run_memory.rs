//! The memory a measured run needs, checked against the memory free before the run is read:
//! what cannot fit is refused in one line, not found out by the kernel's OOM killer.

/// Bytes `identify` and `replay` hold per sample of the run at their peak (the read's arrays,
/// the uniform grid, poses, filtered series, rates, the model samples, the predicted forces),
/// rounded up from the 505 measured: docs/performance.md, Identification.
pub const BYTES_PER_SAMPLE: u64 = 640;

/// The process without the run: the model, the estimator's fixed-size state, the buffers.
pub const BASE_BYTES: u64 = 32 << 20;

/// The bytes a run of `samples` samples needs, with `held` bytes of its file held while it is
/// parsed (a CSV; an MCAP is streamed and holds none).
pub fn need_bytes(samples: u64, held: u64) -> u64 {
    BASE_BYTES
        .saturating_add(samples.saturating_mul(BYTES_PER_SAMPLE))
        .saturating_add(held)
}

/// A run that does not fit in the memory available.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "holds {samples} samples; reading and fitting them needs about {} MB ({} MB and \
     {BYTES_PER_SAMPLE} bytes a sample{}), more than the {} MB of memory available; give a \
     shorter run or free memory",
    mb(*need),
    mb(BASE_BYTES),
    if *held > 0 { ", and the file" } else { "" },
    mb(*free)
)]
pub struct MemoryError {
    pub samples: u64,
    /// Bytes of the file held while it is parsed.
    pub held: u64,
    pub need: u64,
    pub free: u64,
}

fn mb(bytes: u64) -> u64 {
    bytes.div_ceil(1 << 20)
}

/// Refuses a run whose need exceeds `free` bytes (None: unknown, not checked). The message
/// has no file name.
pub fn check(samples: u64, held: u64, free: Option<u64>) -> Result<(), MemoryError> {
    let need = need_bytes(samples, held);
    match free {
        Some(free) if need > free => Err(MemoryError {
            samples,
            held,
            need,
            free,
        }),
        _ => Ok(()),
    }
}

/// Lines and bytes of a file, counted as it streams by: a CSV's need, before it is read.
pub fn count_lines(path: &std::path::Path) -> std::io::Result<(u64, u64)> {
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut buf = vec![0u8; 1 << 16];
    let (mut lines, mut size) = (0u64, 0u64);
    loop {
        let n = match f.read(&mut buf) {
            Ok(0) => return Ok((lines, size)),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        lines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
        size += n as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_beyond_the_memory_free_is_refused_naming_the_figures() {
        // 200 s at 1 kHz: 32 MB + 200 001 x 640 B = 155 MB.
        check(200_001, 0, Some(1 << 30)).unwrap();
        check(200_001, 0, None).unwrap();
        let e = check(200_001, 0, Some(100 << 20)).unwrap_err().to_string();
        assert!(
            e.contains("holds 200001 samples")
                && e.contains("about 155 MB")
                && e.contains("640 bytes a sample")
                && e.contains("100 MB of memory available"),
            "{e}"
        );
        assert_eq!(need_bytes(u64::MAX, 1), u64::MAX);
    }
}
