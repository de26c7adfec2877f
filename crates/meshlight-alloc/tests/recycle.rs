//! [`recycle_big_blocks`] in a process of its own (it turns recycling on
//! for the whole process, which the other tests must not see).
#![allow(unsafe_code)]

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn main() {
    use meshlight_alloc::recycle;
    use std::alloc::{GlobalAlloc, Layout};

    use meshlight_alloc::HugePages;
    let layout = |size: usize| Layout::from_size_align(size, 8).unwrap();
    meshlight_alloc::recycle_big_blocks();
    // SAFETY (every block below): non-zero sizes, each pointer checked,
    // written within its size and freed once with its layout.
    unsafe {
        // A freed block comes back whole to the next request of its size,
        // zeroed when asked although it was written all over.
        let big = layout(1 << 20);
        let a = HugePages.alloc(big);
        assert!(!a.is_null());
        std::ptr::write_bytes(a, 0xab, big.size());
        HugePages.dealloc(a, big);
        assert!(recycle::held() >= big.size(), "kept");
        let z = HugePages.alloc_zeroed(big);
        assert_eq!(z, a, "the kept block is handed out again");
        assert!(
            std::slice::from_raw_parts(z, big.size())
                .iter()
                .all(|&b| b == 0)
        );
        assert_eq!(recycle::held(), 0);

        // Not to a request of less than half its size, and a block under
        // the smallest kept size is freed as usual.
        HugePages.dealloc(z, big);
        let held = recycle::held();
        let small = layout(recycle::MIN + 1000);
        let s = HugePages.alloc(small);
        assert!(
            !s.is_null() && s != z,
            "a kept block at most twice the request"
        );
        assert_eq!(recycle::held(), held);
        HugePages.dealloc(s, small);
        let tiny = layout(recycle::MIN - 16);
        let t = HugePages.alloc(tiny);
        let before = recycle::held();
        HugePages.dealloc(t, tiny);
        assert_eq!(recycle::held(), before, "too small to keep");

        // At most CAP bytes in at most SLOTS blocks.
        // (Sixteen slots of 32 MiB would hold twice the cap.)
        let block = layout(32 << 20);
        let blocks: Vec<*mut u8> = (0..2 * recycle::SLOTS)
            .map(|_| HugePages.alloc(block))
            .collect();
        for &b in &blocks {
            assert!(!b.is_null());
            HugePages.dealloc(b, block);
        }
        assert!(recycle::held() <= recycle::CAP, "{} kept", recycle::held());
        assert!(
            recycle::held() >= recycle::CAP / 2,
            "{} kept",
            recycle::held()
        );
    }

    // Threads taking and keeping blocks side by side never share one: each
    // writes its own mark all over its blocks and finds it intact.
    let workers: Vec<_> = (0..4u8)
        .map(|k| {
            std::thread::spawn(move || {
                let mut seed = 0x9e37_79b9_u64 + u64::from(k);
                let mut live: Vec<(*mut u8, Layout, u8)> = Vec::new();
                for i in 0..3000u32 {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    let size = recycle::MIN + (seed % (3 << 20)) as usize;
                    let l = Layout::from_size_align(size, 8).unwrap();
                    let mark = k.wrapping_mul(64).wrapping_add(i as u8);
                    // SAFETY: as above; each block is this thread's alone
                    // until it frees it.
                    unsafe {
                        let p = HugePages.alloc(l);
                        assert!(!p.is_null());
                        std::ptr::write_bytes(p, mark, size);
                        live.push((p, l, mark));
                        if live.len() > 3 || seed.is_multiple_of(3) {
                            let (q, lq, m) = live.remove((seed % live.len() as u64) as usize);
                            let bytes = std::slice::from_raw_parts(q, lq.size());
                            assert!(
                                bytes.iter().step_by(4093).all(|&b| b == m),
                                "a block was shared"
                            );
                            assert_eq!(bytes[lq.size() - 1], m);
                            HugePages.dealloc(q, lq);
                        }
                    }
                }
                for (q, lq, _) in live {
                    // SAFETY: as above.
                    unsafe { HugePages.dealloc(q, lq) };
                }
            })
        })
        .collect();
    for w in workers {
        w.join().unwrap();
    }
    println!("recycle_big_blocks: kept blocks come back whole, zeroed when asked, never shared");
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn main() {}
