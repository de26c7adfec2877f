//! [`keep_freed_memory`] in a process of its own (it changes the allocator
//! for the whole process, which the other tests must not see).
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout};

use meshlight_alloc::{HugePages, keep_freed_memory};

/// Whether `addr` lies in one of the process's mappings.
fn mapped(addr: usize) -> bool {
    std::fs::read_to_string("/proc/self/maps")
        .unwrap()
        .lines()
        .filter_map(|l| l.split_once(' ')?.0.split_once('-'))
        .filter_map(|(a, b)| {
            Some((
                usize::from_str_radix(a, 16).ok()?,
                usize::from_str_radix(b, 16).ok()?,
            ))
        })
        .any(|(a, b)| (a..b).contains(&addr))
}

/// A freed 64 MiB block stays in the process (by default glibc unmaps it),
/// also one a worker thread freed, and an allocation after it still comes
/// back zeroed although the freed one was written all over.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn main() {
    keep_freed_memory();
    freed_memory_stays_and_comes_back_zeroed();
    std::thread::spawn(freed_memory_stays_and_comes_back_zeroed)
        .join()
        .unwrap();
    println!("keep_freed_memory: freed blocks stay, and come back zeroed");
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn main() {}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn freed_memory_stays_and_comes_back_zeroed() {
    let size = 64 << 20;
    let layout = Layout::from_size_align(size, 16).unwrap();
    // SAFETY: a non-zero size; each pointer is checked, written within its
    // size and freed with its layout; the freed one is only compared.
    unsafe {
        let p = HugePages.alloc(layout);
        assert!(!p.is_null());
        std::ptr::write_bytes(p, 0xab, size);
        let middle = p as usize + size / 2;
        HugePages.dealloc(p, layout);
        assert!(mapped(middle), "the freed block is still the process's");
        let z = HugePages.alloc_zeroed(layout);
        assert!(!z.is_null());
        assert!(std::slice::from_raw_parts(z, size).iter().all(|&b| b == 0));
        HugePages.dealloc(z, layout);
    }
}
