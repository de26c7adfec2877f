//! Wavefront OBJ, parsed here on all cores: `v` (with optional r g b),
//! `vt`, `vn`, `f` with `v`, `v/t`, `v//n` and `v/t/n` corners, negative
//! (relative) indices and n-gons (kept as polygons, to be tessellated like
//! PLY's), `o` / `g`, `usemtl`, and `mtllib` read through the side-file
//! reader (the MTL by tobj's `load_mtl_buf`). A material's Kd gives its
//! faces their colour. `l`, `p`, `s` and unknown statements are left out;
//! a file with vertices and no faces is a point cloud.
//!
//! The text is cut into chunks at line ends. A first pass counts each
//! chunk's lines and `v`, `vt`, `vn` statements, so that the second, which
//! parses the chunks in parallel, knows the base of every relative index
//! and the number of every line. When every corner names its position's
//! own texture coordinate and normal (or none), the vertices are the
//! file's `v` list, unused ones included; otherwise each distinct
//! (v, vt, vn) triple is a vertex, numbered by its first corner.

use std::io::Cursor;

use crate::{ForeignError, Format, Loaded, Place, SideFiles, loaded, unit_to_u8};

/// Whether the first statement (after comments and blank lines) is an OBJ
/// one.
pub(crate) fn looks_like_obj(start: &[u8]) -> bool {
    for line in start.split(|&c| c == b'\n').take(200) {
        let line = crate::trim_start(line);
        if line.is_empty() || line[0] == b'#' {
            continue;
        }
        let word = line
            .split(|c| c.is_ascii_whitespace())
            .next()
            .unwrap_or_default();
        return matches!(
            word,
            b"v" | b"vn" | b"vt" | b"f" | b"o" | b"g" | b"s" | b"mtllib" | b"usemtl" | b"l" | b"p"
        );
    }
    false
}

fn err(place: Place, message: impl Into<String>) -> ForeignError {
    ForeignError::new(Format::Obj, place, message)
}

/// What one chunk of lines holds, its indices made absolute (0-based).
#[derive(Default)]
struct Chunk {
    positions: Vec<[f32; 3]>,
    colours: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    normals: Vec<[f32; 3]>,
    /// How many faces.
    faces: usize,
    /// Each face's corner count; empty while every face is a triangle.
    arity: Vec<u32>,
    /// The vertex of each corner.
    v: Vec<u32>,
    /// The texture coordinate of each corner (`NONE` where it names none);
    /// empty until a corner names one.
    t: Vec<u32>,
    /// The normal of each corner, likewise.
    n: Vec<u32>,
    /// Every corner's vt and vn are its v's own (or absent).
    plain: bool,
    /// Every corner names a normal.
    all_n: bool,
    /// (face number within the chunk, material name) at each `usemtl`.
    materials: Vec<(usize, String)>,
    groups: Vec<String>,
    libraries: Vec<String>,
    /// Lines whose statement is left out (`l`, `p`).
    left_out: usize,
}

/// A chunk's counts, from the first pass.
#[derive(Default, Clone, Copy)]
struct Counts {
    lines: u64,
    v: u64,
    vt: u64,
    vn: u64,
    f: u64,
}

const NONE: u32 = u32::MAX;

fn statement(line: &[u8]) -> (&[u8], &[u8]) {
    let line = crate::trim_start(line);
    let end = line
        .iter()
        .position(|c| c.is_ascii_whitespace())
        .unwrap_or(line.len());
    (&line[..end], &line[end..])
}

/// The lines of a chunk that ends with a newline, found with memchr.
fn lines(chunk: &[u8]) -> impl Iterator<Item = &[u8]> {
    let mut start = 0;
    memchr::memchr_iter(b'\n', chunk).map(move |end| {
        let line = &chunk[start..end];
        start = end + 1;
        line
    })
}

fn count(chunk: &[u8]) -> Counts {
    let mut c = Counts::default();
    for line in lines(chunk) {
        c.lines += 1;
        match statement(line).0 {
            b"v" => c.v += 1,
            b"vt" => c.vt += 1,
            b"vn" => c.vn += 1,
            b"f" => c.f += 1,
            _ => {}
        }
    }
    c
}

fn words(rest: &[u8]) -> impl Iterator<Item = &[u8]> {
    rest.split(|c| c.is_ascii_whitespace())
        .filter(|w| !w.is_empty())
}

fn number(w: &[u8], line: u64) -> Result<f32, ForeignError> {
    fast_float2::parse(w).map_err(|_| {
        err(
            Place::Line(line),
            format!(
                "`{}` is not a number",
                String::from_utf8_lossy(&w[..w.len().min(40)])
            ),
        )
    })
}

/// An index as written (1-based, or negative: back from the current end)
/// made 0-based and checked against the count so far (`seen`) and the
/// whole file's (`total`, since a positive index may point forward).
fn index(w: &[u8], seen: u64, total: u64, what: &str, line: u64) -> Result<u32, ForeignError> {
    let Some(v) = integer(w) else {
        return Err(not_an_index(w, what, line));
    };
    resolve(v, seen, total, what, line)
}

/// An index as written (1-based, or negative: back from `seen`) made
/// 0-based and checked (see [`index`]).
#[inline]
fn resolve(v: i64, seen: u64, total: u64, what: &str, line: u64) -> Result<u32, ForeignError> {
    let abs = if v > 0 {
        v - 1
    } else if v < 0 {
        seen as i64 + v
    } else {
        -1
    };
    if abs < 0 || abs as u64 >= total || (v < 0 && abs as u64 >= seen) {
        return Err(out_of_range(v, seen, total, what, line));
    }
    Ok(abs as u32)
}

#[cold]
fn not_an_index(w: &[u8], what: &str, line: u64) -> ForeignError {
    err(
        Place::Line(line),
        format!(
            "`{}` is not a {what} index",
            String::from_utf8_lossy(&w[..w.len().min(40)])
        ),
    )
}

#[cold]
fn out_of_range(v: i64, seen: u64, total: u64, what: &str, line: u64) -> ForeignError {
    err(
        Place::Line(line),
        format!("a face uses {what} {v}, and there are {seen} before it ({total} in the file)"),
    )
}

/// A cursor over one line: the hot statements (`v`, `f`) are read with it,
/// a token at a time, with no slices split out first. A `#` ends the line.
struct Cursor1<'a> {
    b: &'a [u8],
    i: usize,
}

impl Chunk {
    /// One face corner (0-based indices, `NONE` for an absent part).
    #[inline]
    fn corner(&mut self, v: u32, t: u32, n: u32) {
        // A list starts at its first named part, the corners before it
        // filled in as naming none.
        if t != NONE || !self.t.is_empty() {
            self.t.resize(self.v.len(), NONE);
            self.t.push(t);
        }
        if n != NONE || !self.n.is_empty() {
            self.n.resize(self.v.len(), NONE);
            self.n.push(n);
        }
        self.v.push(v);
        self.plain &= (t == NONE || t == v) && (n == NONE || n == v);
        self.all_n &= n != NONE;
    }

    /// A face of `k` corners.
    #[inline]
    fn face(&mut self, k: usize) {
        if k != 3 || !self.arity.is_empty() {
            self.arity.resize(self.faces, 3);
            self.arity.push(k as u32);
        }
        self.faces += 1;
    }

    /// Corner `i`'s (v, vt, vn).
    fn key(&self, i: usize) -> [u32; 3] {
        [
            self.v[i],
            self.t.get(i).copied().unwrap_or(NONE),
            self.n.get(i).copied().unwrap_or(NONE),
        ]
    }

    /// Each face's corner count, the triangles' too.
    fn arities(&self) -> impl Iterator<Item = u32> + '_ {
        let tri = if self.arity.is_empty() { self.faces } else { 0 };
        self.arity
            .iter()
            .copied()
            .chain(std::iter::repeat_n(3, tri))
    }
}

impl<'a> Cursor1<'a> {
    fn skip(&mut self) {
        while self.i < self.b.len() && matches!(self.b[self.i], b' ' | b'\t' | b'\r') {
            self.i += 1;
        }
    }

    /// At the end of the line (or a comment), after any blanks.
    fn done(&mut self) -> bool {
        self.skip();
        self.i >= self.b.len() || self.b[self.i] == b'#'
    }

    /// The next blank-delimited token.
    fn token(&mut self) -> &'a [u8] {
        self.skip();
        let start = self.i;
        while self.i < self.b.len() && !matches!(self.b[self.i], b' ' | b'\t' | b'\r') {
            self.i += 1;
        }
        &self.b[start..self.i]
    }

    /// A signed decimal integer at the cursor, stopping at the first byte
    /// that is not a digit; `None` (the cursor left where it was) for no
    /// digits or more than 18.
    #[inline]
    fn int(&mut self) -> Option<i64> {
        let b = self.b;
        let mut i = self.i;
        let neg = match b.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        let mut v = 0i64;
        while let Some(&d) = b.get(i) {
            if !d.is_ascii_digit() {
                break;
            }
            // More than 18 digits is no index (and would overflow).
            if i - start == 18 {
                return None;
            }
            v = v * 10 + i64::from(d - b'0');
            i += 1;
        }
        if i == start {
            return None;
        }
        self.i = i;
        Some(if neg { -v } else { v })
    }

    /// A face corner `v`, `v/t`, `v//n` or `v/t/n` read in place (the
    /// parts as written, 0 for a part that is absent), which must end at a
    /// blank, a `#` or the line's end; `None` (the cursor where it was)
    /// when it is not one.
    #[inline]
    fn corner(&mut self) -> Option<[i64; 3]> {
        let at = self.i;
        // Absent parts stay 0; a part written as 0 is refused below (the
        // token path names it).
        let mut out = [0i64; 3];
        let mut zero = false;
        let ok = (|| {
            out[0] = self.int()?;
            if self.b.get(self.i) == Some(&b'/') {
                self.i += 1;
                if self.b.get(self.i) != Some(&b'/') {
                    out[1] = self.int()?;
                    zero |= out[1] == 0;
                }
                if self.b.get(self.i) == Some(&b'/') {
                    self.i += 1;
                    out[2] = self.int()?;
                    zero |= out[2] == 0;
                }
            }
            match self.b.get(self.i) {
                None | Some(b' ' | b'\t' | b'\r' | b'#') => Some(()),
                _ => None,
            }
        })();
        if ok.is_none() || out[0] == 0 || zero {
            self.i = at;
            return None;
        }
        Some(out)
    }

    /// The next number, which must end at a blank or the line's end.
    fn float(&mut self, line: u64) -> Result<f32, ForeignError> {
        self.skip();
        let rest = &self.b[self.i..];
        match fast_float2::parse_partial::<f32, _>(rest) {
            Ok((v, n))
                if rest
                    .get(n)
                    .is_none_or(|c| matches!(c, b' ' | b'\t' | b'\r' | b'#')) =>
            {
                self.i += n;
                Ok(v)
            }
            _ => {
                let w = self.token();
                Err(err(
                    Place::Line(line),
                    format!(
                        "`{}` is not a number",
                        String::from_utf8_lossy(&w[..w.len().min(40)])
                    ),
                ))
            }
        }
    }
}

/// A decimal integer with an optional sign, or `None`.
fn integer(w: &[u8]) -> Option<i64> {
    let (neg, digits) = match w.first()? {
        b'-' => (true, &w[1..]),
        b'+' => (false, &w[1..]),
        _ => (false, w),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut v = 0i64;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v * 10 + i64::from(d - b'0');
    }
    Some(if neg { -v } else { v })
}

fn parse_chunk(
    text: &[u8],
    base: Counts,
    own: Counts,
    total: Counts,
) -> Result<Chunk, ForeignError> {
    // The first pass's counts size every list once.
    let mut c = Chunk {
        positions: Vec::with_capacity(own.v as usize),
        uvs: Vec::with_capacity(own.vt as usize),
        normals: Vec::with_capacity(own.vn as usize),
        v: Vec::with_capacity(3 * own.f as usize),
        plain: true,
        all_n: true,
        ..Chunk::default()
    };
    let mut line = base.lines;
    for raw in lines(text) {
        line += 1;
        let (word, rest) = statement(raw);
        // `v` and `f` stop at a `#` as they read; the others are cut there.
        let rest = if matches!(word, b"v" | b"f") {
            rest
        } else {
            match memchr::memchr(b'#', rest) {
                Some(h) => &rest[..h],
                None => rest,
            }
        };
        match word {
            b"v" => {
                let mut cur = Cursor1 { b: rest, i: 0 };
                let mut p = [0f32; 6];
                let mut n = 0;
                while !cur.done() && n < 7 {
                    let x = cur.float(line)?;
                    if n < 6 {
                        p[n] = x;
                    }
                    n += 1;
                }
                if n < 3 {
                    return Err(err(
                        Place::Line(line),
                        format!("a vertex with {n} coordinates"),
                    ));
                }
                c.positions.push([p[0], p[1], p[2]]);
                // x y z r g b (a w of 4 numbers is not a colour).
                if n == 6 || n == 7 {
                    c.colours.push([p[3], p[4], p[5]]);
                }
            }
            b"vt" => {
                let mut t = [0f32; 2];
                for (k, w) in words(rest).take(2).enumerate() {
                    t[k] = number(w, line)?;
                }
                c.uvs.push(t);
            }
            b"vn" => {
                let mut t = [0f32; 3];
                let mut n = 0;
                for (k, w) in words(rest).take(3).enumerate() {
                    t[k] = number(w, line)?;
                    n += 1;
                }
                if n < 3 {
                    return Err(err(Place::Line(line), format!("a normal with {n} values")));
                }
                c.normals.push(t);
            }
            b"f" => {
                let seen = [
                    base.v + c.positions.len() as u64,
                    base.vt + c.uvs.len() as u64,
                    base.vn + c.normals.len() as u64,
                ];
                let before = c.v.len();
                let mut cur = Cursor1 { b: rest, i: 0 };
                while !cur.done() {
                    // The common corner, read in place; anything else (an
                    // error to name, a zero) by the token path below.
                    if let Some([v, t, n]) = cur.corner() {
                        let v = resolve(v, seen[0], total.v, "vertex", line)?;
                        let t = if t == 0 {
                            NONE
                        } else {
                            resolve(t, seen[1], total.vt, "texture coordinate", line)?
                        };
                        let n = if n == 0 {
                            NONE
                        } else {
                            resolve(n, seen[2], total.vn, "normal", line)?
                        };
                        c.corner(v, t, n);
                        continue;
                    }
                    let w = cur.token();
                    // v, v/t, v//n or v/t/n: the parts found by hand.
                    let s1 = w.iter().position(|&b| b == b'/');
                    let (pv, rest) = match s1 {
                        Some(k) => (&w[..k], Some(&w[k + 1..])),
                        None => (w, None),
                    };
                    let (pt, pn) = match rest {
                        Some(r) => match r.iter().position(|&b| b == b'/') {
                            Some(k) => (&r[..k], &r[k + 1..]),
                            None => (r, &r[r.len()..]),
                        },
                        None => (&w[w.len()..], &w[w.len()..]),
                    };
                    let v = index(pv, seen[0], total.v, "vertex", line)?;
                    let t = if pt.is_empty() {
                        NONE
                    } else {
                        index(pt, seen[1], total.vt, "texture coordinate", line)?
                    };
                    let n = if pn.is_empty() {
                        NONE
                    } else {
                        index(pn, seen[2], total.vn, "normal", line)?
                    };
                    c.corner(v, t, n);
                }
                // A face of fewer than 3 corners is kept, as PLY's are: the
                // tessellation drops it and counts it.
                let k = c.v.len() - before;
                if k > 0 {
                    c.face(k);
                }
            }
            b"usemtl" => c
                .materials
                .push((c.faces, String::from_utf8_lossy(rest).trim().to_owned())),
            b"o" | b"g" => {
                let name = String::from_utf8_lossy(rest).trim().to_owned();
                if !name.is_empty() && !c.groups.contains(&name) {
                    c.groups.push(name);
                }
            }
            b"mtllib" => c
                .libraries
                .push(String::from_utf8_lossy(rest).trim().to_owned()),
            b"l" | b"p" => c.left_out += 1,
            _ => {}
        }
    }
    Ok(c)
}

/// The text cut into about `parts` chunks, each ending with a newline.
fn chunks(text: &[u8], parts: usize) -> Vec<&[u8]> {
    let mut out = Vec::with_capacity(parts);
    let step = text.len().div_ceil(parts.max(1)).max(1 << 16);
    let mut at = 0;
    while at < text.len() {
        let end = (at + step).min(text.len());
        let end = match memchr::memchr(b'\n', &text[end..]) {
            Some(k) => end + k + 1,
            None => text.len(),
        };
        out.push(&text[at..end]);
        at = end;
    }
    out
}

pub(crate) fn read(bytes: &[u8], side: SideFiles<'_>) -> Result<Loaded, ForeignError> {
    use rayon::prelude::*;
    // The statements are ASCII: the bytes are parsed as they are (names
    // are decoded where they are kept); only UTF-16 is decoded first.
    let text: std::borrow::Cow<'_, [u8]> = match bytes {
        [0xFE, 0xFF, ..] | [0xFF, 0xFE, ..] => match text_of(bytes) {
            std::borrow::Cow::Owned(s) => std::borrow::Cow::Owned(s.into_bytes()),
            std::borrow::Cow::Borrowed(s) => std::borrow::Cow::Borrowed(s.as_bytes()),
        },
        [0xEF, 0xBB, 0xBF, rest @ ..] => std::borrow::Cow::Borrowed(rest),
        _ => std::borrow::Cow::Borrowed(bytes),
    };
    // A last line without its newline gets one (a copy, for that file only).
    let text: std::borrow::Cow<'_, [u8]> = if text.ends_with(b"\n") || text.is_empty() {
        text
    } else {
        let mut t = text.into_owned();
        t.push(b'\n');
        t.into()
    };
    let text: &[u8] = &text;
    let parts = chunks(text, 8 * rayon::current_num_threads());
    let counts: Vec<Counts> = parts.par_iter().map(|c| count(c)).collect();
    let mut bases = Vec::with_capacity(counts.len());
    let mut total = Counts::default();
    for c in &counts {
        bases.push(total);
        total.lines += c.lines;
        total.v += c.v;
        total.vt += c.vt;
        total.vn += c.vn;
        total.f += c.f;
    }
    if total.v > u64::from(u32::MAX - 1) {
        return Err(err(
            Place::File,
            format!("{} vertices, more than 32-bit indices name", total.v),
        ));
    }
    let parsed: Vec<Chunk> = parts
        .par_iter()
        .zip(bases.par_iter().zip(counts.par_iter()))
        .map(|(c, (&b, &own))| parse_chunk(c, b, own, total))
        .collect::<Result<_, _>>()?;
    let gather = |f: &(dyn Fn(&Chunk) -> usize + Sync)| parsed.iter().map(f).sum::<usize>();
    let mut mesh = meshlight_ply::PlyMesh::default();
    let nv = gather(&|c| c.positions.len());
    mesh.positions.reserve(nv);
    mesh.positions.par_extend(
        parsed
            .par_iter()
            .flat_map_iter(|c| c.positions.iter().copied()),
    );
    let all_coloured = gather(&|c| c.colours.len()) == nv && nv > 0;
    let uvs: Vec<[f32; 2]> = parsed.iter().flat_map(|c| c.uvs.iter().copied()).collect();
    let normals: Vec<[f32; 3]> = parsed
        .iter()
        .flat_map(|c| c.normals.iter().copied())
        .collect();
    let faces = gather(&|c| c.faces);
    let corner_count = gather(&|c| c.v.len());
    let all_triangles = parsed.iter().all(|c| c.arity.is_empty());
    // The vertex model: positions alone, positions with their own vt and vn,
    // or one vertex per distinct (v, vt, vn).
    let plain = parsed.iter().all(|c| c.plain);
    // Texture coordinates when any face gives them (a face without takes
    // (0, 0): an untextured part beside a textured one).
    let with_t = corner_count > 0 && parsed.iter().any(|c| !c.t.is_empty());
    let with_n = corner_count > 0 && parsed.iter().all(|c| c.all_n);
    let any_n = parsed.iter().any(|c| !c.n.is_empty());
    let colours: Option<Vec<[u8; 4]>> = all_coloured.then(|| {
        parsed
            .iter()
            .flat_map(|c| c.colours.iter())
            .map(|c| [unit_to_u8(c[0]), unit_to_u8(c[1]), unit_to_u8(c[2]), 255])
            .collect()
    });
    let mut notes = Vec::new();
    let indices: Vec<u32> = if plain {
        // Texture coordinates and normals follow the positions when each
        // position has its own.
        mesh.uvs = (with_t && uvs.len() >= nv).then(|| uvs[..nv].to_vec());
        mesh.normals = (with_n && normals.len() >= nv).then(|| normals[..nv].to_vec());
        mesh.colors = colours;
        let mut v: Vec<u32> = Vec::with_capacity(corner_count);
        v.par_extend(parsed.par_iter().flat_map_iter(|c| c.v.iter().copied()));
        v
    } else {
        let mut corners: Vec<[u32; 3]> = Vec::with_capacity(corner_count);
        corners.par_extend(
            parsed
                .par_iter()
                .flat_map_iter(|c| (0..c.v.len()).map(|i| c.key(i))),
        );
        let (keys, indices) = crate::weld::dedup(corners.len(), |start, keys| {
            keys.extend_from_slice(
                &corners[start..(start + crate::weld::BLOCK).min(corners.len())],
            );
        });
        let p = &mesh.positions;
        let positions: Vec<[f32; 3]> = keys.par_iter().map(|k| p[k[0] as usize]).collect();
        mesh.uvs = with_t.then(|| {
            keys.par_iter()
                .map(|k| uvs.get(k[1] as usize).copied().unwrap_or([0.0; 2]))
                .collect()
        });
        mesh.normals = with_n.then(|| keys.par_iter().map(|k| normals[k[2] as usize]).collect());
        mesh.colors = colours.map(|c| keys.par_iter().map(|k| c[k[0] as usize]).collect());
        mesh.positions = positions;
        indices
    };
    if any_n && !with_n {
        notes.push("only some faces give normals (vn); the normals are computed".into());
    }
    // Materials: each face's `usemtl` name, then its MTL colour.
    let libraries: Vec<String> = parsed
        .iter()
        .flat_map(|c| c.libraries.iter().cloned())
        .collect();
    let mut materials: Vec<tobj::Material> = Vec::new();
    for lib in &libraries {
        match side(lib) {
            Ok(b) => match tobj::load_mtl_buf(&mut Cursor::new(text_of(&b).as_bytes())) {
                Ok((m, _)) => materials.extend(m),
                Err(e) => notes.push(format!("material library {lib} cannot be read: {e}")),
            },
            Err(e) => notes.push(format!("material library {lib}: {e}")),
        }
    }
    let uses: Vec<(usize, String)> = {
        let mut face_base = 0;
        let mut out = Vec::new();
        for c in &parsed {
            out.extend(c.materials.iter().map(|(f, n)| (face_base + f, n.clone())));
            face_base += c.faces;
        }
        out
    };
    let kd = |name: &str| -> Option<[u8; 4]> {
        materials
            .iter()
            .find(|m| m.name == name)
            .and_then(|m| m.diffuse)
            .map(|d| [unit_to_u8(d[0]), unit_to_u8(d[1]), unit_to_u8(d[2]), 255])
    };
    if uses.iter().any(|(_, n)| kd(n).is_some()) {
        let mut fc = vec![[204, 204, 204, 255]; faces];
        for (k, (start, name)) in uses.iter().enumerate() {
            let end = uses.get(k + 1).map_or(faces, |u| u.0);
            if let Some(c) = kd(name) {
                fc[*start..end].fill(c);
            }
        }
        mesh.face_colors = Some(fc);
    }
    // Textures: each material's map_Kd, read once, on the faces that use it.
    let mut images: Vec<(String, Option<u32>)> = Vec::new();
    let mut found = Vec::new();
    let mut texture_of = |name: &str, notes: &mut Vec<String>| -> Option<u32> {
        let file = materials
            .iter()
            .find(|m| m.name == name)
            .and_then(|m| m.diffuse_texture.as_deref())
            .map(texture_file)
            .filter(|f| !f.is_empty())?;
        if let Some((_, k)) = images.iter().find(|(f, _)| *f == file) {
            return *k;
        }
        let k = crate::texture::load(&file, side, true, notes).map(|t| {
            found.push(t);
            found.len() as u32 - 1
        });
        images.push((file, k));
        k
    };
    let mut per_face = vec![meshlight_ply::Textures::NONE; faces];
    let mut any = false;
    for (k, (start, name)) in uses.iter().enumerate() {
        let end = uses.get(k + 1).map_or(faces, |u| u.0);
        if let Some(t) = texture_of(name, &mut notes) {
            per_face[*start..end].fill(t);
            any = true;
        }
    }
    if any {
        if mesh.uvs.is_some() {
            mesh.textures = meshlight_ply::Textures {
                images: found,
                per_face: Some(per_face),
                corner_uvs: None,
            };
        } else {
            notes.push(
                "the materials have textures, but no face gives texture coordinates (vt); drawn without them"
                    .into(),
            );
        }
    }
    mesh.faces = if all_triangles {
        meshlight_ply::Faces::Triangles { indices }
    } else {
        let mut offsets = Vec::with_capacity(faces + 1);
        offsets.push(0u32);
        let mut at = 0u32;
        for a in parsed.iter().flat_map(Chunk::arities) {
            at += a;
            offsets.push(at);
        }
        crate::off::faces(offsets, indices)
    };
    if mesh.positions.is_empty() {
        return Err(err(Place::File, "no vertex and no face"));
    }
    if mesh.faces.is_empty() {
        // A point cloud: every vertex, with its colour.
        mesh.uvs = None;
        mesh.normals = (normals.len() == mesh.positions.len()).then_some(normals);
    }
    let mut out = loaded(Format::Obj, mesh);
    out.notes = notes;
    let left_out = gather(&|c| c.left_out);
    if left_out > 0 {
        out.left_out.push(format!(
            "{left_out} line and point statements (l, p) left out"
        ));
    }
    let groups: Vec<String> = {
        let mut g: Vec<String> = Vec::new();
        for name in parsed.iter().flat_map(|c| c.groups.iter()) {
            if !g.contains(name) {
                g.push(name.clone());
            }
        }
        g
    };
    if !groups.is_empty() {
        let names: Vec<&str> = groups.iter().map(String::as_str).collect();
        out.details.push(("groups".into(), list(&names)));
    }
    if !materials.is_empty() {
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        out.details.push(("materials".into(), list(&names)));
        let textures: Vec<&str> = materials
            .iter()
            .filter_map(|m| m.diffuse_texture.as_deref())
            .collect();
        if !textures.is_empty() {
            out.details.push(("textures".into(), list(&textures)));
        }
    }
    Ok(out)
}

/// The file as text: UTF-16 (with its byte-order mark) decoded, and bytes
/// that are not UTF-8 (Latin-1 names, say) replaced.
fn text_of(bytes: &[u8]) -> std::borrow::Cow<'_, str> {
    let utf16 = |le: bool| -> String {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|c| {
                if le {
                    u16::from_le_bytes([c[0], c[1]])
                } else {
                    u16::from_be_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16_lossy(&units)
    };
    match bytes {
        [0xFE, 0xFF, ..] => utf16(false).into(),
        [0xFF, 0xFE, ..] => utf16(true).into(),
        [0xEF, 0xBB, 0xBF, rest @ ..] => String::from_utf8_lossy(rest),
        _ => String::from_utf8_lossy(bytes),
    }
}

/// The file a `map_Kd` value names: its options (`-o 0 0`, `-clamp on`,
/// `-bm 1`, ...) left out.
fn texture_file(value: &str) -> String {
    let words: Vec<&str> = value.split_whitespace().collect();
    let mut i = 0;
    while i < words.len() && words[i].starts_with('-') && words[i].len() > 1 {
        i += 1;
        // The option's arguments: numbers, or on/off.
        while i < words.len()
            && (words[i].parse::<f64>().is_ok() || matches!(words[i], "on" | "off"))
            && i + 1 < words.len()
        {
            i += 1;
        }
    }
    words[i.min(words.len())..].join(" ")
}

/// The `mtllib` names of an OBJ's statements (each line's rest, as the
/// reader takes it), in order, each once.
pub(crate) fn library_names(bytes: &[u8]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for at in memchr::memmem::find_iter(bytes, b"mtllib") {
        let line_start = bytes[..at]
            .iter()
            .rposition(|&c| c == b'\n')
            .map_or(0, |k| k + 1);
        if !crate::trim_start(&bytes[line_start..at]).is_empty() {
            continue;
        }
        let end = memchr::memchr(b'\n', &bytes[at..]).map_or(bytes.len(), |k| at + k);
        let line = &bytes[at..end];
        let (word, rest) = statement(line);
        if word != b"mtllib" {
            continue;
        }
        let rest = match memchr::memchr(b'#', rest) {
            Some(h) => &rest[..h],
            None => rest,
        };
        let name = String::from_utf8_lossy(rest).trim().to_owned();
        if !name.is_empty() && !out.contains(&name) {
            out.push(name);
        }
    }
    out
}

/// The images an MTL's `map_Kd` lines name (options left out), each once.
pub(crate) fn mtl_texture_names(bytes: &[u8]) -> Vec<String> {
    let text = text_of(bytes);
    let mut out: Vec<String> = Vec::new();
    for line in text.lines() {
        let line = line.trim_start();
        let Some((key, value)) = line.split_once(char::is_whitespace) else {
            continue;
        };
        if key.eq_ignore_ascii_case("map_Kd") {
            let file = texture_file(value.trim());
            if !file.is_empty() && !out.contains(&file) {
                out.push(file);
            }
        }
    }
    out
}

/// Up to 8 names, then how many more.
pub(crate) fn list(names: &[&str]) -> String {
    let mut s = names.iter().take(8).copied().collect::<Vec<_>>().join(", ");
    if names.len() > 8 {
        s.push_str(&format!(" and {} more", names.len() - 8));
    }
    s
}
