//! Headers that lie about their counts must fail fast, without allocating for
//! the rows they claim. A counting allocator measures the peak heap use.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use meshlight_ply::{ErrorKind, ReadOptions, read};

struct Counting;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator and only adds bookkeeping.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let now = CURRENT.fetch_add(layout.size(), Ordering::SeqCst) + layout.size();
        PEAK.fetch_max(now, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        CURRENT.fetch_sub(layout.size(), Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = CURRENT.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    let out = f();
    (out, PEAK.load(Ordering::SeqCst) - base)
}

const LIMIT: usize = 1 << 20;

#[test]
fn lying_counts_fail_fast_with_little_memory() {
    let files: Vec<Vec<u8>> = vec![
        b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nend_header\n\0\0\0\0".to_vec(),
        b"ply\nformat binary_big_endian 1.0\nelement face 18446744073709551615\nproperty list uchar int vertex_indices\nend_header\n\x03".to_vec(),
        b"ply\nformat ascii 1.0\nelement vertex 9000000000\nproperty float x\nproperty float y\nend_header\n1 2\n".to_vec(),
        b"ply\nformat ascii 1.0\nelement face 5000000000\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n".to_vec(),
        // A list that claims 4 billion items in a tiny file.
        b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uint int vertex_indices\nend_header\n\xff\xff\xff\xff\x01\0\0\0".to_vec(),
        b"ply\nformat ascii 1.0\nelement face 1\nproperty list uint int vertex_indices\nend_header\n4294967295 1 2 3\n".to_vec(),
    ];
    for (i, bytes) in files.iter().enumerate() {
        for strict in [false, true] {
            let (result, peak) =
                peak_during(|| read(bytes, &ReadOptions::new().with_strict(strict)));
            let e = result.expect_err("must be rejected");
            assert!(
                matches!(
                    e.kind,
                    ErrorKind::TooManyRows { .. }
                        | ErrorKind::UnexpectedEof { .. }
                        | ErrorKind::UnexpectedEol { .. }
                ),
                "file {i}: {e}"
            );
            assert!(
                peak < LIMIT,
                "file {i}: peak heap {peak} bytes for a {} byte file",
                bytes.len()
            );
        }
    }
}

/// A long first list row must not make the parallel ascii driver size every
/// row's list by it: 2000 rows after one row of 100 000 items.
#[test]
fn a_long_first_row_does_not_size_every_row() {
    let rows = 2000;
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement face {rows}\nproperty list uint int vertex_indices\nend_header\n"
    );
    text.push_str("100000");
    for i in 0..100_000 {
        text.push_str(&format!(" {}", i % 10));
    }
    text.push('\n');
    for _ in 1..rows {
        text.push_str("1 0\n");
    }
    let opts = ReadOptions::new().with_parallel(meshlight_ply::Parallel::Always);
    let (result, peak) = peak_during(|| read(text.as_bytes(), &opts));
    let data = result.expect("valid file");
    assert_eq!(data.elements[0].def.count, rows as u64);
    // 100 002 values of 4 bytes, plus offsets: far below rows x 100 000 x 4 bytes.
    assert!(peak < 16 << 20, "peak heap {peak}");
}
