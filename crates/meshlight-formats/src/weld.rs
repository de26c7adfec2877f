//! Deduplication of 96-bit keys on all cores: STL's weld (positions equal
//! bit for bit) and OBJ's (v, vt, vn) corners.
//!
//! The keys are numbered in the order of their first item, whatever the
//! thread count. Three passes, each on all cores:
//! 1. **Blocks.** Each block of [`BLOCK`] items is deduplicated on its own
//!    by an open-addressing table small enough to stay in a core's cache
//!    (its slots are indices into the block's distinct keys, in first-seen
//!    order). Each item's number in its block goes straight into the output.
//! 2. **Merge.** Each block's distinct keys are split by hash into
//!    [`SHARDS`] runs. Each shard walks the blocks in order with a table of
//!    its own, and finds each key's first (block, place). The firsts, in
//!    (block, place) order, are the vertices: numbered by a prefix sum over
//!    the blocks, every other place takes its first's number. A shard
//!    writes its answers in its own runs' order, along memory: stored at
//!    each key's place in its block instead, they were cache misses that
//!    cost more than the tables.
//! 3. **Numbers.** Each item's block number is mapped to its vertex.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

/// Items per block: the block's table (at most twice its distinct keys, in
/// `u32` slots) then fits in a core's level-2 cache for a typical mesh,
/// whose block holds about a sixth as many distinct keys. A multiple of 3,
/// so that a block of triangle corners holds whole triangles.
pub(crate) const BLOCK: usize = 3 << 14;
/// Shards of the merge: enough that each shard's table is small.
const SHARDS: usize = 256;

type Key = [u32; 3];

/// A block's keys with their places, grouped by shard, and where each
/// shard's run starts (`SHARDS + 1` offsets).
type Grouped = (Vec<(Key, u32)>, Vec<u32>);

#[inline]
fn hash(k: &Key) -> u64 {
    let a = (u64::from(k[0]) | (u64::from(k[1]) << 32)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let b = (u64::from(k[2]) ^ a.rotate_left(31)).wrapping_mul(0xD6E8_FEB8_6659_FD93);
    b ^ (b >> 29)
}

/// An open-addressing set of keys stored elsewhere: each slot is 0 (empty)
/// or 1 + the key's index in the caller's list. Kept at most half full.
struct Table {
    slots: Vec<u32>,
    shift: u32,
}

impl Table {
    fn new() -> Table {
        Table::with_bits(12)
    }

    fn with_bits(bits: u32) -> Table {
        Table {
            slots: vec![0; 1 << bits],
            shift: 64 - bits,
        }
    }

    fn clear(&mut self) {
        self.slots.fill(0);
    }

    /// The index of `k` in `keys`, or `None` after recording that `k` is
    /// about to be pushed as `keys[keys.len()]`.
    #[inline]
    fn find_or_insert(&mut self, k: &Key, h: u64, keys: &[Key]) -> Option<u32> {
        let mask = self.slots.len() - 1;
        let mut s = (h >> self.shift) as usize;
        loop {
            let v = self.slots[s];
            if v == 0 {
                self.slots[s] = keys.len() as u32 + 1;
                if 2 * (keys.len() + 1) > self.slots.len() {
                    self.grow(keys, *k);
                }
                return None;
            }
            if keys[(v - 1) as usize] == *k {
                return Some(v - 1);
            }
            s = (s + 1) & mask;
        }
    }

    /// Doubles the table; `pending` is the key just recorded and not yet
    /// pushed.
    #[cold]
    fn grow(&mut self, keys: &[Key], pending: Key) {
        let bits = 64 - self.shift + 1;
        *self = Table::with_bits(bits);
        let mask = self.slots.len() - 1;
        for (i, k) in keys.iter().chain(std::iter::once(&pending)).enumerate() {
            let mut s = (hash(k) >> self.shift) as usize;
            while self.slots[s] != 0 {
                s = (s + 1) & mask;
            }
            self.slots[s] = i as u32 + 1;
        }
    }
}

/// The distinct keys of `n` items, in the order of their first item, and
/// each item's number among them. `fill(start, keys)` pushes the keys of
/// the items `start..(start + BLOCK).min(n)` (`start` is a multiple of
/// [`BLOCK`]): a block is read in one sweep, which is several times faster
/// than a call per item.
pub(crate) fn dedup(n: usize, fill: impl Fn(usize, &mut Vec<Key>) + Sync) -> (Vec<Key>, Vec<u32>) {
    let mut indices = vec![0u32; n];
    // 1. Blocks: distinct keys in first-seen order; each item's number
    //    among its block's keys written into `indices`.
    let blocks: Vec<Vec<Key>> = indices
        .par_chunks_mut(BLOCK)
        .enumerate()
        .map_init(
            || (Table::new(), Vec::with_capacity(BLOCK)),
            |(table, keys), (b, out)| {
                table.clear();
                keys.clear();
                fill(b * BLOCK, keys);
                assert_eq!(keys.len(), out.len(), "a block's keys");
                let mut distinct: Vec<Key> = Vec::with_capacity(out.len() / 4);
                for (k, o) in keys.iter().zip(out.iter_mut()) {
                    *o = match table.find_or_insert(k, hash(k), &distinct) {
                        Some(at) => at,
                        None => {
                            distinct.push(*k);
                            distinct.len() as u32 - 1
                        }
                    };
                }
                distinct
            },
        )
        .collect();
    if blocks.len() <= 1 {
        return (blocks.into_iter().next().unwrap_or_default(), indices);
    }
    // 2. Merge. Each block's keys, grouped by shard (a counting sort),
    //    with their places.
    let shard_of = |h: u64| (h & (SHARDS as u64 - 1)) as usize;
    let grouped: Vec<Grouped> = blocks
        .par_iter()
        .map(|d| {
            let shards: Vec<u16> = d.iter().map(|k| shard_of(hash(k)) as u16).collect();
            let mut start = vec![0u32; SHARDS + 1];
            for &s in &shards {
                start[s as usize + 1] += 1;
            }
            for s in 0..SHARDS {
                start[s + 1] += start[s];
            }
            let mut at = start.clone();
            let mut out = vec![([0u32; 3], 0u32); d.len()];
            for (l, (k, &s)) in d.iter().zip(&shards).enumerate() {
                out[at[s as usize] as usize] = (*k, l as u32);
                at[s as usize] += 1;
            }
            (out, start)
        })
        .collect();
    let code = |b: usize, l: usize| ((b as u64) << 32) | l as u64;
    // Each grouped place's first, written by its shard in grouped order (so
    // that the stores run along memory), then put back in block order.
    let found: Vec<Vec<AtomicU64>> = grouped
        .par_iter()
        .map(|(out, _)| (0..out.len()).map(|_| AtomicU64::new(0)).collect())
        .collect();
    (0..SHARDS).into_par_iter().for_each(|s| {
        let mut table = Table::new();
        let mut keys: Vec<Key> = Vec::new();
        let mut codes: Vec<u64> = Vec::new();
        for (b, (out, start)) in grouped.iter().enumerate() {
            let run = start[s] as usize..start[s + 1] as usize;
            for (&(k, l), f) in out[run.clone()].iter().zip(&found[b][run]) {
                let c = match table.find_or_insert(&k, hash(&k), &keys) {
                    Some(at) => codes[at as usize],
                    None => {
                        keys.push(k);
                        codes.push(code(b, l as usize));
                        code(b, l as usize)
                    }
                };
                f.store(c, Ordering::Relaxed);
            }
        }
    });
    let first: Vec<Vec<u64>> = grouped
        .par_iter()
        .zip(found.par_iter())
        .map(|((out, _), f)| {
            let mut v = vec![0u64; out.len()];
            for (&(_, l), x) in out.iter().zip(f) {
                v[l as usize] = x.load(Ordering::Relaxed);
            }
            v
        })
        .collect();
    drop((found, grouped));
    let firsts: Vec<u32> = first
        .par_iter()
        .enumerate()
        .map(|(b, f)| {
            f.iter()
                .enumerate()
                .filter(|(l, x)| **x == code(b, *l))
                .count() as u32
        })
        .collect();
    let mut base = Vec::with_capacity(firsts.len());
    let mut total = 0u32;
    for &c in &firsts {
        base.push(total);
        total += c;
    }
    // A first's vertex number, and u32::MAX for the other places.
    let own: Vec<Vec<u32>> = first
        .par_iter()
        .enumerate()
        .map(|(b, f)| {
            let mut next = base[b];
            f.iter()
                .enumerate()
                .map(|(l, x)| {
                    if *x == code(b, l) {
                        next += 1;
                        next - 1
                    } else {
                        u32::MAX
                    }
                })
                .collect()
        })
        .collect();
    let mut positions: Vec<Key> = Vec::with_capacity(total as usize);
    positions.par_extend(
        blocks
            .par_iter()
            .zip(own.par_iter())
            .flat_map_iter(|(d, o)| {
                d.iter()
                    .zip(o)
                    .filter(|(_, id)| **id != u32::MAX)
                    .map(|(k, _)| *k)
            }),
    );
    drop(blocks);
    // 3. Numbers: every place's vertex, then every item's.
    indices
        .par_chunks_mut(BLOCK)
        .zip(first.par_iter())
        .for_each(|(out, f)| {
            let number: Vec<u32> = f
                .iter()
                .map(|x| {
                    let c = *x;
                    own[(c >> 32) as usize][(c & 0xFFFF_FFFF) as usize]
                })
                .collect();
            for o in out {
                *o = number[*o as usize];
            }
        });
    (positions, indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table grows past its first size and still finds every key.
    #[test]
    fn table_grows_and_finds() {
        let mut t = Table::new();
        let mut keys: Vec<Key> = Vec::new();
        for i in 0..20_000u32 {
            let k = [i, i ^ 7, 3];
            assert_eq!(t.find_or_insert(&k, hash(&k), &keys), None);
            keys.push(k);
        }
        for (i, k) in keys.iter().enumerate() {
            assert_eq!(t.find_or_insert(k, hash(k), &keys), Some(i as u32));
        }
    }

    /// All-distinct keys over several blocks (a triangle soup: every
    /// block's table grows to its limit), then the same keys again in
    /// reverse: each item is numbered by its first appearance.
    #[test]
    fn soup_then_repeats() {
        let n = 3 * BLOCK + 17;
        let key = |i: usize| -> Key {
            let j = if i < n { i } else { 2 * n - 1 - i } as u32;
            [j, j.wrapping_mul(2_654_435_761), 9]
        };
        let (keys, indices) = dedup(2 * n, |start, out| {
            out.extend((start..(start + BLOCK).min(2 * n)).map(key));
        });
        assert_eq!(keys.len(), n);
        assert!(keys.iter().enumerate().all(|(i, k)| *k == key(i)));
        assert!(
            indices[..n]
                .iter()
                .enumerate()
                .all(|(i, &v)| v as usize == i)
        );
        assert!(
            indices[n..]
                .iter()
                .enumerate()
                .all(|(i, &v)| v as usize == n - 1 - i)
        );
    }
}
