//! The global allocator of meshlight's binary and benchmarks.
//!
//! A mesh of 7.2M triangles lives in buffers of 40 to 90 MB each, and every
//! stage makes fresh ones (positions, indices, normals, depth and id buffers).
//! Touching a fresh buffer costs a page fault per 4 KiB page: about 10,000
//! faults for one 43 MB normal buffer, which was a third of the time of the
//! area-weighted vertex normals. On Linux, a buffer the kernel is told to back
//! with transparent huge pages faults once per 2 MiB instead.
//!
//! [`HugePages`] is the system allocator, plus one `madvise(MADV_HUGEPAGE)` on
//! the whole pages inside every allocation of [`THRESHOLD`] bytes or more (on
//! `alloc`, `alloc_zeroed` and `realloc`). Small allocations are untouched. It
//! changes nothing where transparent huge pages are `never`, and is the plain
//! system allocator on other systems. The advice is only a hint: if it fails,
//! the memory is still valid and simply keeps small pages.
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOC: meshlight_alloc::HugePages = meshlight_alloc::HugePages;
//! ```
//!
//! This is the one crate of the workspace with `unsafe` code: implementing
//! [`GlobalAlloc`] is unsafe by definition, and so is the `madvise` call.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};

/// Allocations at least this big are advised to use huge pages (4 MiB: two
/// huge pages, so there is always a whole aligned one inside).
pub const THRESHOLD: usize = 4 << 20;

/// The system allocator, asking for transparent huge pages on big allocations.
#[derive(Debug, Clone, Copy, Default)]
pub struct HugePages;

/// Tells the kernel that the whole pages inside `ptr..ptr + size` may use huge pages.
#[cfg(target_os = "linux")]
fn advise(ptr: *mut u8, size: usize) {
    const PAGE: usize = 4096;
    let start = (ptr as usize).next_multiple_of(PAGE);
    let end = (ptr as usize + size) & !(PAGE - 1);
    if end > start {
        // SAFETY: the range lies inside memory the system allocator has just
        // handed out, and MADV_HUGEPAGE only sets a flag on its mapping: it
        // never changes the contents or the validity of any byte.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_ptr: *mut u8, _size: usize) {}

#[inline]
fn big(ptr: *mut u8, size: usize) -> *mut u8 {
    if size >= THRESHOLD && !ptr.is_null() {
        advise(ptr, size);
    }
    ptr
}

// SAFETY: every method forwards to `System` with the caller's arguments
// unchanged, so `System`'s guarantees hold; `big` only advises the kernel about
// memory that was just returned.
unsafe impl GlobalAlloc for HugePages {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded unchanged (see the impl).
        big(unsafe { System.alloc(layout) }, layout.size())
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded unchanged (see the impl).
        big(unsafe { System.alloc_zeroed(layout) }, layout.size())
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged (see the impl).
        unsafe { System.dealloc(ptr, layout) }
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: forwarded unchanged (see the impl).
        big(unsafe { System.realloc(ptr, layout, new_size) }, new_size)
    }
}

/// Keeps the memory that a process frees for its next allocations, instead
/// of handing it back to the system (glibc on Linux; elsewhere nothing).
///
/// By default glibc serves every allocation over 32 MiB with a mapping of
/// its own and unmaps it on free (a worker thread's arena does so whatever
/// the settings, hence one arena for all threads), so each stage of a big mesh (the file's
/// bytes, the edge map of orientation, the normals, the depth and id
/// buffers) gets pages the kernel has to fault in and clear again: with
/// 7.2M triangles, page clearing was two thirds of orientation's time. With
/// big allocations from the heap (no separate mappings) and no trimming of
/// its top, a stage reuses the pages an earlier one freed. The cost is that
/// the process keeps its peak memory until it exits, which suits a
/// command-line run; a long-lived host (the Python module) does not call it.
/// Call it first thing in `main`, before the threads start.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes the allocator's tuning parameters; with
    // no other thread running yet nothing races with it, and allocations
    // already made stay valid (they are freed the way they were made).
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Big and small allocations through the allocator hold what is written to
    /// them, come back zeroed when asked, and keep their contents across realloc.
    #[test]
    fn big_and_small_allocations_behave() {
        for size in [16, THRESHOLD - 1, THRESHOLD, 3 * THRESHOLD + 123] {
            let layout = Layout::from_size_align(size, 16).unwrap();
            // SAFETY: a non-zero size; the pointer is checked, written within
            // its size and freed with its layout.
            unsafe {
                let z = HugePages.alloc_zeroed(layout);
                assert!(!z.is_null());
                assert!(std::slice::from_raw_parts(z, size).iter().all(|&b| b == 0));
                HugePages.dealloc(z, layout);

                let p = HugePages.alloc(layout);
                assert!(!p.is_null());
                for i in (0..size).step_by(4093) {
                    *p.add(i) = (i % 251) as u8;
                }
                let q = HugePages.realloc(p, layout, 2 * size);
                assert!(!q.is_null());
                for i in (0..size).step_by(4093) {
                    assert_eq!(*q.add(i), (i % 251) as u8);
                }
                HugePages.dealloc(q, Layout::from_size_align(2 * size, 16).unwrap());
            }
        }
    }

    /// On Linux, the mapping that holds a big allocation carries the kernel's
    /// huge-page advice flag (`hg` in /proc/self/smaps), and a small one is
    /// left alone. (Whether the kernel then finds free huge pages is its business.)
    #[cfg(target_os = "linux")]
    #[test]
    fn big_allocations_are_advised() {
        let flags_of = |addr: usize| -> String {
            let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
            let mut inside = false;
            for line in smaps.lines() {
                if let Some((range, _)) = line.split_once(' ')
                    && let Some((a, b)) = range.split_once('-')
                    && let (Ok(a), Ok(b)) =
                        (usize::from_str_radix(a, 16), usize::from_str_radix(b, 16))
                {
                    inside = (a..b).contains(&addr);
                } else if inside && let Some(flags) = line.strip_prefix("VmFlags:") {
                    return flags.to_string();
                }
            }
            panic!("no mapping holds {addr:#x}");
        };
        let size = 4 * THRESHOLD;
        let layout = Layout::from_size_align(size, 16).unwrap();
        // SAFETY: a non-zero size, freed with its layout; the address is only read.
        unsafe {
            let p = HugePages.alloc(layout);
            assert!(!p.is_null());
            let flags = flags_of(p as usize + size / 2);
            HugePages.dealloc(p, layout);
            assert!(
                flags.split_whitespace().any(|f| f == "hg"),
                "flags: {flags}"
            );
        }
    }
}
