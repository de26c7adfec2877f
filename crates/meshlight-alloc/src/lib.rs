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
// memory that was just returned. With recycling on, a freed block may be kept
// instead of freed and handed out again whole to one later request it fits
// (see `recycle`): it is a live `System` block owned by no one in between.
unsafe impl GlobalAlloc for HugePages {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if let Some(p) = recycle::take(layout) {
            return p;
        }
        // SAFETY: forwarded unchanged (see the impl).
        big(unsafe { System.alloc(layout) }, layout.size())
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if let Some(p) = recycle::take(layout) {
            // SAFETY: the block holds at least `layout.size()` bytes.
            unsafe { std::ptr::write_bytes(p, 0, layout.size()) };
            return p;
        }
        // SAFETY: forwarded unchanged (see the impl).
        big(unsafe { System.alloc_zeroed(layout) }, layout.size())
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if recycle::put(ptr, layout) {
            return;
        }
        // SAFETY: forwarded unchanged (see the impl).
        unsafe { System.dealloc(ptr, layout) }
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: forwarded unchanged (see the impl).
        big(unsafe { System.realloc(ptr, layout, new_size) }, new_size)
    }
}

/// Keeps a few freed big blocks for the next requests they fit, for a host
/// that frees and asks again for the same sizes over and over (a batch of
/// thumbnails: the same stages, the same buffer sizes, file after file),
/// where glibc would unmap or trim them and the kernel fault them in and
/// clear them again. Only this allocator's blocks (Rust's), never the host's
/// own `malloc`. Lock-free (slots taken and filled by compare-and-swap), so a
/// `fork()`ed child finds no lock held.
///
/// Off until [`recycle_big_blocks`]. A block of [`recycle::MIN`] bytes or
/// more (and at most [`recycle::MAX`]), of the plain alignment, is kept in
/// one of [`recycle::SLOTS`] slots while the kept bytes stay under
/// [`recycle::CAP`]; a request takes a kept block whose usable size is
/// between its size and twice its size.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
pub mod recycle {
    use std::alloc::Layout;
    use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

    /// The smallest block kept.
    pub const MIN: usize = 256 << 10;
    /// The largest block kept.
    pub const MAX: usize = 64 << 20;
    /// How many blocks are kept at most.
    pub const SLOTS: usize = 16;
    /// How many bytes are kept at most (roughly: two threads may each pass
    /// the check at once).
    pub const CAP: usize = 256 << 20;
    /// The alignment glibc's `malloc` gives every block.
    const PLAIN_ALIGN: usize = 16;

    pub(crate) static ON: AtomicBool = AtomicBool::new(false);
    static HELD: AtomicUsize = AtomicUsize::new(0);
    /// Each slot: a kept block's address in the low 48 bits (0 when empty,
    /// [`BUSY`] while being filled) under a count of the slot's fillings in
    /// the high 16, beside the block's usable size. A taker reads the size
    /// after the word (which was published after it) and owns the block once
    /// its swap of that very word (same address, same filling) succeeds, so
    /// no thread reads or hands out a block another may have taken.
    static KEPT: [AtomicU64; SLOTS] = [const { AtomicU64::new(0) }; SLOTS];
    static SIZE: [AtomicUsize; SLOTS] = [const { AtomicUsize::new(0) }; SLOTS];
    const ADDR: u64 = (1 << 48) - 1;
    const BUSY: u64 = 1;

    fn fits(layout: Layout) -> bool {
        layout.align() <= PLAIN_ALIGN && (MIN..=MAX).contains(&layout.size())
    }

    /// A kept block for `layout`, taken out of its slot.
    #[inline]
    pub(crate) fn take(layout: Layout) -> Option<*mut u8> {
        if !ON.load(Ordering::Relaxed) || !fits(layout) {
            return None;
        }
        let want = layout.size();
        for (slot, size) in KEPT.iter().zip(&SIZE) {
            let word = slot.load(Ordering::Acquire);
            let addr = word & ADDR;
            if addr == 0 || addr == BUSY {
                continue;
            }
            let size = size.load(Ordering::Relaxed);
            if size < want || size > 2 * want {
                continue;
            }
            if slot
                .compare_exchange(word, word & !ADDR, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok()
            {
                HELD.fetch_sub(size, Ordering::Relaxed);
                return Some(addr as usize as *mut u8);
            }
        }
        None
    }

    /// Keeps `p` (being freed with `layout`) when there is room: true when
    /// kept, and then it must not be freed.
    #[inline]
    pub(crate) fn put(p: *mut u8, layout: Layout) -> bool {
        let addr = p as usize as u64;
        if !ON.load(Ordering::Relaxed) || !fits(layout) || addr & !ADDR != 0 {
            return false;
        }
        // SAFETY: `p` is a live block of the system allocator (glibc's),
        // being freed by its owner (this thread).
        let usable = unsafe { libc::malloc_usable_size(p.cast()) };
        if HELD.load(Ordering::Relaxed) + usable > CAP {
            return false;
        }
        for (slot, size) in KEPT.iter().zip(&SIZE) {
            let word = slot.load(Ordering::Relaxed);
            if word & ADDR != 0 {
                continue;
            }
            let next = (word & !ADDR).wrapping_add(1 << 48);
            if slot
                .compare_exchange(word, next | BUSY, Ordering::Acquire, Ordering::Relaxed)
                .is_ok()
            {
                size.store(usable, Ordering::Relaxed);
                HELD.fetch_add(usable, Ordering::Relaxed);
                slot.store(next | addr, Ordering::Release);
                return true;
            }
        }
        false
    }

    /// How many bytes are kept now.
    #[must_use]
    pub fn held() -> usize {
        HELD.load(Ordering::Relaxed)
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
mod recycle {
    use std::alloc::Layout;
    #[inline]
    pub(crate) fn take(_: Layout) -> Option<*mut u8> {
        None
    }
    #[inline]
    pub(crate) fn put(_: *mut u8, _: Layout) -> bool {
        false
    }
}

/// Turns on the recycling of freed big blocks ([`recycle`]) for the rest of
/// the process: for a long-lived host (the Python module), where
/// [`keep_freed_memory`] would keep all its memory. Nothing elsewhere than
/// glibc on Linux.
pub fn recycle_big_blocks() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    recycle::ON.store(true, std::sync::atomic::Ordering::Relaxed);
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
