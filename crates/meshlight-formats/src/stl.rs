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
    // The corners' bits, read straight from the file by the weld, a block
    // of whole facets at a time.
    let corners = |start: usize, keys: &mut Vec<[u32; 3]>| {
        let facets = start / 3..((start + crate::weld::BLOCK) / 3).min(n as usize);
        for r in body[50 * facets.start..50 * facets.end].chunks_exact(50) {
            for c in 0..3 {
                let word = |j: usize| {
                    let o = 12 + 12 * c + 4 * j;
                    u32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]])
                };
                keys.push([word(0), word(1), word(2)]);
            }
        }
    };
    let attrs: Vec<u16> = body
        .par_chunks_exact(50)
        .map(|r| u16::from_le_bytes([r[48], r[49]]))
        .collect();
    let face_colors = facet_colours(&attrs, magics);
    let (positions, indices) = weld_with(3 * n as usize, corners);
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
    weld_with(corners.len(), |start, keys| {
        let end = (start + crate::weld::BLOCK).min(corners.len());
        keys.extend(corners[start..end].iter().map(|c| c.map(f32::to_bits)));
    })
}

/// [`weld`] of `n` corners whose bits `fill` gives a block at a time (read
/// from a file's bytes, with no list of corners made first), as
/// [`crate::weld::dedup`] asks.
fn weld_with(
    n: usize,
    fill: impl Fn(usize, &mut Vec<[u32; 3]>) + Sync,
) -> (Vec<[f32; 3]>, Vec<u32>) {
    let (keys, indices) = crate::weld::dedup(n, fill);
    let positions = keys
        .into_par_iter()
        .map(|k| k.map(f32::from_bits))
        .collect();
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
