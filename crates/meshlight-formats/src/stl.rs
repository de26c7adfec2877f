//! STL, binary and ascii. Facets are welded into shared vertices (positions
//! equal bit for bit), so that normals and crease angles see a surface.
//!
//! A binary file is an 80-byte header, a facet count `n`, and `n` records
//! of 50 bytes (normal, three corners, two attribute bytes). SolidWorks
//! starts some binary headers with "solid", so a file whose size is exactly
//! `84 + 50 n` is binary whatever its first word. The attribute bytes carry
//! colour in two conventions:
//! - VisCAM and SolidView: bit 15 set means a colour, blue in bits 0-4,
//!   green 5-9, red 10-14;
//! - Materialise Magics, whose header has `COLOR=` and four bytes (the
//!   object's colour): bit 15 clear means the facet's own colour, red in
//!   bits 0-4, green 5-9, blue 10-14; set means the object's.

use std::sync::atomic::{AtomicU64, Ordering};

use meshlight_ply::Faces;
use rayon::prelude::*;

use crate::{ForeignError, Format, Loaded, Place, loaded};

/// Whether `bytes` is a binary STL: at least 84 bytes, and exactly
/// `84 + 50 n` for the facet count `n` it declares.
pub(crate) fn is_binary(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        bytes.len() as u64 == 84 + 50 * n
    }
}

/// Whether a file that starts with "solid" is ascii: it is no binary STL
/// of the right size, and its first 512 bytes hold no NUL (a binary one's
/// facet count and floats do; a truncated binary file is so reported as
/// truncated).
pub(crate) fn is_ascii(bytes: &[u8]) -> bool {
    !is_binary(bytes)
        && crate::trim_start(bytes).starts_with(b"solid")
        && !bytes[..bytes.len().min(512)].contains(&0)
}

pub(crate) fn read(bytes: &[u8]) -> Result<Loaded, ForeignError> {
    if is_ascii(bytes) {
        return read_ascii(bytes);
    }
    read_binary(bytes)
}

fn err(place: Place, message: impl Into<String>) -> ForeignError {
    ForeignError::new(Format::Stl, place, message)
}

fn read_binary(bytes: &[u8]) -> Result<Loaded, ForeignError> {
    if bytes.len() < 84 {
        return Err(err(
            Place::Offset(bytes.len() as u64),
            format!(
                "the file ends after {} bytes, inside the 84-byte header of a binary STL",
                bytes.len()
            ),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let need = 84 + 50 * n;
    if (bytes.len() as u64) < need {
        let whole = (bytes.len() as u64 - 84) / 50;
        return Err(err(
            Place::Offset(84 + 50 * whole),
            format!(
                "truncated: the header declares {n} facets ({need} bytes), the file has {} bytes ({whole} whole facets)",
                bytes.len()
            ),
        ));
    }
    let body = &bytes[84..need as usize];
    let header = &bytes[..80];
    let magics = magics_colour(header);
    // Each corner's bits, read straight from the file by the weld.
    let corner = |i: usize| -> [u32; 3] {
        let at = 50 * (i / 3) + 12 + 12 * (i % 3);
        std::array::from_fn(|c| {
            let o = at + 4 * c;
            u32::from_le_bytes([body[o], body[o + 1], body[o + 2], body[o + 3]])
        })
    };
    let attrs: Vec<u16> = body
        .par_chunks_exact(50)
        .map(|r| u16::from_le_bytes([r[48], r[49]]))
        .collect();
    let face_colors = facet_colours(&attrs, magics);
    let (positions, indices) = weld_with(3 * n as usize, corner);
    let mesh = meshlight_ply::PlyMesh {
        positions,
        faces: Faces::Triangles { indices },
        face_colors,
        ..meshlight_ply::PlyMesh::default()
    };
    let mut l = loaded(Format::Stl, mesh);
    l.details.push(("stl".into(), "binary".into()));
    l.details.push(("facets".into(), n.to_string()));
    if let Some(c) = magics {
        l.details.push((
            "colour".into(),
            format!("Magics object colour {} {} {}", c[0], c[1], c[2]),
        ));
    }
    Ok(l)
}

/// The object colour of a Materialise Magics header (`COLOR=` then R G B A).
fn magics_colour(header: &[u8]) -> Option<[u8; 4]> {
    let at = memchr::memmem::find(header, b"COLOR=")? + 6;
    let c = header.get(at..at + 4)?;
    Some([c[0], c[1], c[2], c[3]])
}

/// Per-facet colours from the attribute bytes, when any facet has one.
fn facet_colours(attrs: &[u16], magics: Option<[u8; 4]>) -> Option<Vec<[u8; 4]>> {
    let five = |v: u16| ((u32::from(v & 31) * 255 + 15) / 31) as u8;
    match magics {
        Some(object) => Some(
            attrs
                .par_iter()
                .map(|&a| {
                    if a & 0x8000 != 0 {
                        object
                    } else {
                        [five(a), five(a >> 5), five(a >> 10), 255]
                    }
                })
                .collect(),
        ),
        None => {
            if !attrs.par_iter().any(|&a| a & 0x8000 != 0) {
                return None;
            }
            // Facets without the flag keep the default grey of a mesh
            // without colours.
            Some(
                attrs
                    .par_iter()
                    .map(|&a| {
                        if a & 0x8000 != 0 {
                            [five(a >> 10), five(a >> 5), five(a), 255]
                        } else {
                            [204, 204, 204, 255]
                        }
                    })
                    .collect(),
            )
        }
    }
}

/// Welds corners into shared vertices: positions equal bit for bit become
/// one vertex, numbered in the order of their first corner. Returns the
/// vertices and one index per corner.
///
/// On all cores: each block of corners is deduplicated on its own (its
/// distinct positions in the order first seen), then the blocks' distinct
/// positions are merged in block order, which numbers every position by its
/// first corner in the whole list; last, each corner is mapped through its
/// block's numbers.
#[must_use]
pub fn weld(corners: &[[f32; 3]]) -> (Vec<[f32; 3]>, Vec<u32>) {
    weld_with(corners.len(), |i| corners[i].map(f32::to_bits))
}

/// [`weld`] of `n` corners whose bits `corner` gives (read from a file's
/// bytes, with no list of corners made first).
fn weld_with(n: usize, corner: impl Fn(usize) -> [u32; 3] + Sync) -> (Vec<[f32; 3]>, Vec<u32>) {
    let (keys, indices) = dedup(n, corner);
    let positions = keys
        .into_par_iter()
        .map(|k| k.map(f32::from_bits))
        .collect();
    (positions, indices)
}

/// The distinct keys of `n` items (`key` gives item `i`'s), in the order
/// of their first item, and each item's number among them, on all cores
/// (the weld's work; OBJ's (v, vt, vn) corners use it too).
pub(crate) fn dedup(
    n: usize,
    corner: impl Fn(usize) -> [u32; 3] + Sync,
) -> (Vec<[u32; 3]>, Vec<u32>) {
    const BLOCK: usize = 1 << 18;
    // Per block: its distinct keys in first-seen order, and each corner's
    // number among them.
    let blocks: Vec<(Vec<[u32; 3]>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let c = b * BLOCK..((b + 1) * BLOCK).min(n);
            let mut map: rustc_hash::FxHashMap<[u32; 3], u32> = rustc_hash::FxHashMap::default();
            map.reserve(c.len() / 2);
            let mut distinct = Vec::with_capacity(c.len() / 2);
            let local = c
                .map(|i| {
                    let k = corner(i);
                    *map.entry(k).or_insert_with(|| {
                        distinct.push(k);
                        (distinct.len() - 1) as u32
                    })
                })
                .collect();
            (distinct, local)
        })
        .collect();
    // The merge, on all cores: the distinct keys are split by hash into
    // shards; each shard walks the blocks in order and finds, for each of
    // its keys, the first (block, place) that holds it. The firsts, in
    // (block, place) order, are the vertices: numbered by a prefix sum over
    // the blocks, every other place takes its first's number.
    const SHARDS: usize = 64;
    let shard = |k: &[u32; 3]| -> usize {
        let h =
            (u64::from(k[0]) ^ u64::from(k[1]).rotate_left(21) ^ u64::from(k[2]).rotate_left(42))
                .wrapping_mul(0x9E37_79B9_7F4A_7C15);
        (h >> 58) as usize
    };
    let by_shard: Vec<Vec<Vec<u32>>> = blocks
        .par_iter()
        .map(|(distinct, _)| {
            let mut v = vec![Vec::new(); SHARDS];
            for (l, k) in distinct.iter().enumerate() {
                v[shard(k)].push(l as u32);
            }
            v
        })
        .collect();
    let code = |b: usize, l: usize| ((b as u64) << 32) | l as u64;
    let first: Vec<Vec<AtomicU64>> = blocks
        .par_iter()
        .map(|(d, _)| (0..d.len()).map(|_| AtomicU64::new(0)).collect())
        .collect();
    (0..SHARDS).into_par_iter().for_each(|s| {
        let mut map: rustc_hash::FxHashMap<[u32; 3], u64> = rustc_hash::FxHashMap::default();
        for (b, places) in by_shard.iter().enumerate() {
            for &l in &places[s] {
                let k = blocks[b].0[l as usize];
                let f = *map.entry(k).or_insert(code(b, l as usize));
                first[b][l as usize].store(f, Ordering::Relaxed);
            }
        }
    });
    drop(by_shard);
    let firsts: Vec<u32> = first
        .par_iter()
        .enumerate()
        .map(|(b, f)| {
            f.iter()
                .enumerate()
                .filter(|(l, x)| x.load(Ordering::Relaxed) == code(b, *l))
                .count() as u32
        })
        .collect();
    let mut base = Vec::with_capacity(firsts.len());
    let mut total = 0u32;
    for &c in &firsts {
        base.push(total);
        total += c;
    }
    let own: Vec<Vec<u32>> = first
        .par_iter()
        .enumerate()
        .map(|(b, f)| {
            let mut next = base[b];
            f.iter()
                .enumerate()
                .map(|(l, x)| {
                    if x.load(Ordering::Relaxed) == code(b, l) {
                        next += 1;
                        next - 1
                    } else {
                        u32::MAX
                    }
                })
                .collect()
        })
        .collect();
    let numbers: Vec<Vec<u32>> = first
        .par_iter()
        .map(|f| {
            f.iter()
                .map(|x| {
                    let c = x.load(Ordering::Relaxed);
                    own[(c >> 32) as usize][(c & 0xFFFF_FFFF) as usize]
                })
                .collect()
        })
        .collect();
    let mut positions: Vec<[u32; 3]> = Vec::with_capacity(total as usize);
    positions.par_extend(
        blocks
            .par_iter()
            .zip(own.par_iter())
            .flat_map_iter(|((d, _), o)| {
                d.iter()
                    .zip(o)
                    .filter(|(_, id)| **id != u32::MAX)
                    .map(|(k, _)| *k)
            }),
    );
    let mut indices = Vec::with_capacity(n);
    indices.par_extend(
        blocks
            .par_iter()
            .zip(numbers.par_iter())
            .flat_map_iter(|((_, local), number)| local.iter().map(move |&l| number[l as usize])),
    );
    (positions, indices)
}

/// Ascii STL: `solid`, then `facet normal`, `outer loop`, three `vertex`
/// lines, `endloop`, `endfacet`, and `endsolid`; several solids may follow
/// one another.
fn read_ascii(bytes: &[u8]) -> Result<Loaded, ForeignError> {
    let mut corners: Vec<[f32; 3]> = Vec::new();
    let mut solids: Vec<(String, u64)> = Vec::new();
    let mut open = false;
    let mut in_loop = 0usize; // corners seen in the current loop, +1 when open
    let mut line_no = 0u64;
    for line in bytes.split(|&c| c == b'\n') {
        line_no += 1;
        let mut words = line
            .split(|c| c.is_ascii_whitespace())
            .filter(|w| !w.is_empty());
        let Some(word) = words.next() else { continue };
        let here = Place::Line(line_no);
        match word {
            b"solid" => {
                if open {
                    return Err(err(
                        here,
                        "`solid` inside a solid (no `endsolid` before it)",
                    ));
                }
                open = true;
                let name: Vec<&[u8]> = words.collect();
                solids.push((String::from_utf8_lossy(&name.join(&b' ')).into_owned(), 0));
            }
            b"endsolid" => {
                if !open {
                    return Err(err(here, "`endsolid` outside a solid"));
                }
                open = false;
            }
            b"facet" | b"outer" | b"endfacet" => {
                if !open {
                    return Err(err(
                        here,
                        format!("`{}` outside a solid", String::from_utf8_lossy(word)),
                    ));
                }
            }
            b"endloop" => {
                if in_loop != 4 {
                    return Err(err(
                        here,
                        format!(
                            "a facet with {} vertices (STL facets have 3)",
                            in_loop.saturating_sub(1)
                        ),
                    ));
                }
                in_loop = 0;
                if let Some(s) = solids.last_mut() {
                    s.1 += 1;
                }
            }
            b"vertex" => {
                if !open {
                    return Err(err(here, "`vertex` outside a solid"));
                }
                let mut p = [0f32; 3];
                for (k, v) in p.iter_mut().enumerate() {
                    let w = words.next().ok_or_else(|| {
                        err(here, format!("`vertex` with {k} coordinates, not 3"))
                    })?;
                    *v = fast_float2::parse(w).map_err(|_| {
                        err(
                            here,
                            format!("`{}` is not a number", String::from_utf8_lossy(w)),
                        )
                    })?;
                }
                corners.push(p);
                in_loop = in_loop.max(1) + 1;
            }
            _ => {
                return Err(err(
                    here,
                    format!(
                        "unknown keyword `{}`",
                        String::from_utf8_lossy(&word[..word.len().min(40)])
                    ),
                ));
            }
        }
        if word == b"outer" {
            in_loop = 1;
        }
    }
    if open {
        return Err(err(
            Place::Line(line_no),
            "the file ends inside a solid (no `endsolid`)",
        ));
    }
    if !corners.len().is_multiple_of(3) {
        return Err(err(Place::Line(line_no), "the file ends inside a facet"));
    }
    let (positions, indices) = weld(&corners);
    let mesh = meshlight_ply::PlyMesh {
        positions,
        faces: Faces::Triangles { indices },
        ..meshlight_ply::PlyMesh::default()
    };
    let mut l = loaded(Format::Stl, mesh);
    l.details.push(("stl".into(), "ascii".into()));
    l.details
        .push(("facets".into(), (corners.len() / 3).to_string()));
    l.details.push((
        "solids".into(),
        solids
            .iter()
            .map(|(n, c)| {
                if n.is_empty() {
                    format!("(unnamed) {c} facets")
                } else {
                    format!("{n} {c} facets")
                }
            })
            .collect::<Vec<_>>()
            .join(", "),
    ));
    Ok(l)
}
