//! Whether an image fits in memory, checked before the rasterizer
//! allocates for it: a buffer too big for the machine (or for the process's
//! address-space limit) is an error in words, never an abort.

use crate::PipelineError;

/// About how many bytes a CPU render at this size holds at its peak: per
/// sample a triangle id and a depth (8 bytes), per pixel the RGBA image
/// and the rows being encoded (8 bytes), and each shadowed light's maps.
/// Measured here: 4096x4096 peaks at 212 MB (12.6 bytes a pixel), with 2x2
/// samples at 606 MB, and the estimate stays above the buffers themselves.
#[must_use]
pub fn render_bytes(width: u32, height: u32, samples: u32, shadow_maps: u64, map_size: u32) -> u64 {
    let pixels = u64::from(width) * u64::from(height);
    let samples = pixels * u64::from(samples) * u64::from(samples);
    samples * 8 + pixels * 8 + shadow_maps * u64::from(map_size) * u64::from(map_size) * 4
}

/// What this process may still allocate, when the system says: the memory
/// available (`MemAvailable` and free swap) and, under an address-space
/// limit (`ulimit -v`), what is left below it. `None` where it cannot be
/// told (not Linux).
#[must_use]
pub fn available_bytes() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib = |text: &str, key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line.split_whitespace()
            .nth(1)?
            .parse::<u64>()
            .ok()
            .map(|k| k * 1024)
    };
    let mut free =
        kib(&meminfo, "MemAvailable:")?.saturating_add(kib(&meminfo, "SwapFree:").unwrap_or(0));
    let limits = std::fs::read_to_string("/proc/self/limits").unwrap_or_default();
    let limit = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))
        .and_then(|l| l.split_whitespace().nth(3))
        .and_then(|soft| soft.parse::<u64>().ok());
    if let Some(limit) = limit {
        let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        let used = kib(&status, "VmSize:").unwrap_or(0);
        free = free.min(limit.saturating_sub(used));
    }
    Some(free)
}

/// An error when a render of this size cannot fit in what is available.
///
/// # Errors
/// [`PipelineError::OutOfMemory`] naming the size, what it needs and what
/// there is.
pub fn check_fits(
    need: u64,
    width: u32,
    height: u32,
    available: Option<u64>,
) -> Result<(), PipelineError> {
    match available {
        Some(have) if need > have => Err(PipelineError::OutOfMemory {
            width,
            height,
            need,
            have,
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_counts_samples_pixels_and_maps() {
        // 8 bytes a sample, 8 a pixel, 4 a shadow-map texel.
        assert_eq!(render_bytes(10, 10, 1, 0, 2048), 1600);
        assert_eq!(render_bytes(10, 10, 2, 0, 2048), 400 * 8 + 800);
        assert_eq!(render_bytes(10, 10, 1, 6, 16), 1600 + 6 * 256 * 4);
        assert!(check_fits(100, 1, 1, Some(99)).is_err());
        assert!(check_fits(100, 1, 1, Some(100)).is_ok());
        assert!(check_fits(u64::MAX, 1, 1, None).is_ok());
        let e = check_fits(3 << 30, 16384, 16384, Some(1 << 30))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "not enough memory for a 16384x16384 image: it needs about 3072 MiB, and 1024 MiB are available"
        );
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn this_machine_says_what_is_available() {
        let have = available_bytes().expect("/proc/meminfo");
        assert!(have > 1 << 20, "{have}");
    }
}
