//! Geomview's OFF and its variants: `[ST][C][N][4][n]OFF`, ascii or
//! `OFF BINARY`, with `#` comments and blank lines anywhere.
//!
//! A vertex line holds its coordinates (3, or 4 homogeneous ones for `4OFF`,
//! or the count the `nOFF` line gives), then a normal (`N`), a colour (`C`,
//! 3 or 4 values) and a texture coordinate (`ST`). A face line holds its
//! corner count, the corners, and optionally a colour: 3 or 4 values, bytes
//! when they are whole numbers, else fractions of 1 (a single colour-map
//! index is ignored). The binary variant is big-endian: 32-bit counts and
//! indices, 32-bit floats, and colours as 4 floats.

use meshlight_ply::Faces;

use crate::{ForeignError, Format, Loaded, Place, loaded, unit_to_u8};

/// What the keyword line declares.
#[derive(Debug, Clone, Copy, Default)]
struct Variant {
    st: bool,
    colour: bool,
    normal: bool,
    /// Coordinates per vertex (3, 4 for homogeneous ones, or `nOFF`'s).
    dims: usize,
    homogeneous: bool,
    ndim_given: bool,
    binary: bool,
}

/// Parses the keyword (`COFF`, `4nOFF`, ...), without `BINARY`.
fn variant(word: &[u8]) -> Option<Variant> {
    let rest = word.strip_suffix(b"OFF")?;
    let mut v = Variant {
        dims: 3,
        ..Variant::default()
    };
    let mut r = rest;
    if let Some(t) = r.strip_prefix(b"ST") {
        v.st = true;
        r = t;
    }
    if let Some(t) = r.strip_prefix(b"C") {
        v.colour = true;
        r = t;
    }
    if let Some(t) = r.strip_prefix(b"N") {
        v.normal = true;
        r = t;
    }
    if let Some(t) = r.strip_prefix(b"4") {
        v.homogeneous = true;
        v.dims = 4;
        r = t;
    }
    if let Some(t) = r.strip_prefix(b"n") {
        v.ndim_given = true;
        r = t;
    }
    r.is_empty().then_some(v)
}

/// Whether `start` (the file from its first non-blank byte) opens with an
/// OFF keyword.
pub(crate) fn is_off(mut start: &[u8]) -> bool {
    // Comment lines may come first.
    while start.first() == Some(&b'#') {
        let end = memchr::memchr(b'\n', start).map_or(start.len(), |e| e + 1);
        start = crate::trim_start(&start[end..]);
    }
    let word_end = start
        .iter()
        .position(|c| c.is_ascii_whitespace() || *c == b'#')
        .unwrap_or(start.len());
    word_end > 0 && variant(&start[..word_end]).is_some()
}

fn err(place: Place, message: impl Into<String>) -> ForeignError {
    ForeignError::new(Format::Off, place, message)
}

/// The lines of the file as (1-based line number, words), comments and
/// blank lines left out.
struct Lines<'a> {
    rest: &'a [u8],
    line: u64,
}

impl<'a> Lines<'a> {
    fn next_line(&mut self) -> Option<(u64, Vec<&'a [u8]>)> {
        while !self.rest.is_empty() {
            let end = memchr::memchr(b'\n', self.rest).unwrap_or(self.rest.len());
            let line = &self.rest[..end];
            self.rest = &self.rest[(end + 1).min(self.rest.len())..];
            self.line += 1;
            let line = match memchr::memchr(b'#', line) {
                Some(h) => &line[..h],
                None => line,
            };
            let words: Vec<&[u8]> = line
                .split(|c| c.is_ascii_whitespace())
                .filter(|w| !w.is_empty())
                .collect();
            if !words.is_empty() {
                return Some((self.line, words));
            }
        }
        None
    }
}

fn number<T: std::str::FromStr>(w: &[u8], line: u64, what: &str) -> Result<T, ForeignError> {
    std::str::from_utf8(w)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            err(
                Place::Line(line),
                format!(
                    "{what}: `{}` is not a number of that kind",
                    String::from_utf8_lossy(&w[..w.len().min(40)])
                ),
            )
        })
}

fn float(w: &[u8], line: u64, what: &str) -> Result<f32, ForeignError> {
    fast_float2::parse(w).map_err(|_| {
        err(
            Place::Line(line),
            format!(
                "{what}: `{}` is not a number",
                String::from_utf8_lossy(&w[..w.len().min(40)])
            ),
        )
    })
}

/// A colour from 3 or 4 words: bytes when every word is a whole number,
/// else fractions of 1.
fn colour(words: &[&[u8]], line: u64) -> Result<Option<[u8; 4]>, ForeignError> {
    if words.len() < 3 {
        return Ok(None);
    }
    let whole = words.iter().all(|w| w.iter().all(|c| c.is_ascii_digit()));
    let mut c = [255u8; 4];
    for (k, w) in words.iter().take(4).enumerate() {
        c[k] = if whole {
            number::<u32>(w, line, "colour")?.min(255) as u8
        } else {
            unit_to_u8(float(w, line, "colour")?)
        };
    }
    Ok(Some(c))
}

pub(crate) fn read(bytes: &[u8]) -> Result<Loaded, ForeignError> {
    let mut lines = Lines {
        rest: bytes,
        line: 0,
    };
    let (kw_line, words) = lines
        .next_line()
        .ok_or_else(|| err(Place::File, "the file is empty"))?;
    let mut v = variant(words[0]).ok_or_else(|| {
        err(
            Place::Line(kw_line),
            "the first word is not OFF (or a variant of it)",
        )
    })?;
    let mut after: Vec<&[u8]> = words[1..].to_vec();
    if after.first() == Some(&&b"BINARY"[..]) {
        v.binary = true;
        after.remove(0);
    }
    if v.binary {
        return read_binary(lines.rest, v, bytes.len() - lines.rest.len());
    }
    // The counts (and nOFF's dimension) may share the keyword's line.
    let mut pending = after;
    let mut line = kw_line;
    if v.ndim_given {
        let (l, w) = take(&mut pending, &mut line, &mut lines, "dimension")?;
        let d: usize = number(w, l, "dimension")?;
        if !(1..=16).contains(&d) {
            return Err(err(Place::Line(l), format!("a dimension of {d}")));
        }
        v.dims = d + usize::from(v.homogeneous);
    }
    let (l, w) = take(&mut pending, &mut line, &mut lines, "vertex count")?;
    let nv: u64 = number(w, l, "vertex count")?;
    let (l, w) = take(&mut pending, &mut line, &mut lines, "face count")?;
    let nf: u64 = number(w, l, "face count")?;
    // The edge count is optional on the counts line; anything else there
    // belongs to nothing.
    let counts_line = l;
    // A vertex line takes at least two bytes a coordinate, a face line two.
    let left = lines.rest.len() as u64;
    if nv > left / (2 * v.dims as u64) || nf > left / 2 {
        return Err(err(
            Place::Line(counts_line),
            format!(
                "the counts ({nv} vertices, {nf} faces) cannot fit in the {left} bytes that follow"
            ),
        ));
    }
    let mut mesh = meshlight_ply::PlyMesh::default();
    mesh.positions.reserve(nv as usize);
    let mut normals = v.normal.then(|| Vec::with_capacity(nv as usize));
    let mut colours = v.colour.then(|| Vec::with_capacity(nv as usize));
    let mut uvs = v.st.then(|| Vec::with_capacity(nv as usize));
    for k in 0..nv {
        let (l, w) = lines.next_line().ok_or_else(|| {
            err(
                Place::Line(lines.line),
                format!("the file ends at vertex {k} of {nv}"),
            )
        })?;
        let need = v.dims + if v.normal { 3 } else { 0 } + if v.st { 2 } else { 0 };
        if w.len() < need {
            return Err(err(
                Place::Line(l),
                format!("vertex {k} has {} numbers, {need} expected", w.len()),
            ));
        }
        let mut c = [0f32; 4];
        for (d, word) in w.iter().take(v.dims).enumerate() {
            let x = float(word, l, "coordinate")?;
            if d < 3 || (v.homogeneous && d == v.dims - 1) {
                c[d.min(3)] = x;
            }
        }
        let mut p = [c[0], c[1], c[2]];
        if v.homogeneous {
            let wv = c[3];
            p = p.map(|x| x / wv);
        }
        mesh.positions.push(p);
        let mut at = v.dims;
        if let Some(n) = &mut normals {
            n.push([
                float(w[at], l, "normal")?,
                float(w[at + 1], l, "normal")?,
                float(w[at + 2], l, "normal")?,
            ]);
            at += 3;
        }
        if let Some(cs) = &mut colours {
            // 3 or 4 colour values, then maybe st.
            let tail = w.len() - at - if v.st { 2 } else { 0 };
            let n = tail.min(4);
            cs.push(colour(&w[at..at + n], l)?.unwrap_or([255; 4]));
            at += n;
        }
        if let Some(t) = &mut uvs {
            t.push([
                float(w[at], l, "texture s")?,
                float(w[at + 1], l, "texture t")?,
            ]);
        }
    }
    mesh.normals = normals;
    mesh.colors = colours;
    mesh.uvs = uvs;
    let mut offsets = Vec::with_capacity(nf as usize + 1);
    offsets.push(0u32);
    let mut indices = Vec::with_capacity(3 * nf as usize);
    let mut face_colors: Vec<[u8; 4]> = Vec::new();
    let mut any_colour = false;
    for k in 0..nf {
        let (l, w) = lines.next_line().ok_or_else(|| {
            err(
                Place::Line(lines.line),
                format!("the file ends at face {k} of {nf}"),
            )
        })?;
        let n: usize = number(w[0], l, "corner count")?;
        if w.len() < 1 + n {
            return Err(err(
                Place::Line(l),
                format!("face {k} declares {n} corners and lists {}", w.len() - 1),
            ));
        }
        for word in &w[1..=n] {
            let i: i64 = number(word, l, "vertex index")?;
            if i < 0 || i as u64 >= nv {
                return Err(err(
                    Place::Line(l),
                    format!("face {k} uses vertex {i}, and there are {nv}"),
                ));
            }
            indices.push(i as u32);
        }
        offsets.push(indices.len() as u32);
        let c = colour(&w[1 + n..], l)?;
        any_colour |= c.is_some();
        face_colors.push(c.unwrap_or([204, 204, 204, 255]));
    }
    mesh.face_colors = any_colour.then_some(face_colors);
    mesh.faces = faces(offsets, indices);
    let mut out = loaded(Format::Off, mesh);
    out.details
        .push(("off".into(), String::from_utf8_lossy(words[0]).into_owned()));
    Ok(out)
}

/// The next word of the counts: from the keyword's line first, then from
/// the lines after it.
fn take<'a>(
    pending: &mut Vec<&'a [u8]>,
    line: &mut u64,
    lines: &mut Lines<'a>,
    what: &str,
) -> Result<(u64, &'a [u8]), ForeignError> {
    loop {
        if !pending.is_empty() {
            return Ok((*line, pending.remove(0)));
        }
        let (l, w) = lines.next_line().ok_or_else(|| {
            err(
                Place::Line(*line),
                format!("the file ends before the {what}"),
            )
        })?;
        *line = l;
        *pending = w;
    }
}

/// Triangles when every face is one, else CSR polygons.
pub(crate) fn faces(offsets: Vec<u32>, indices: Vec<u32>) -> Faces {
    if offsets.windows(2).all(|w| w[1] - w[0] == 3) {
        Faces::Triangles { indices }
    } else {
        Faces::Polygons { offsets, indices }
    }
}

fn read_binary(body: &[u8], v: Variant, base: usize) -> Result<Loaded, ForeignError> {
    let mut at = 0usize;
    let word = |at: &mut usize, what: &str| -> Result<[u8; 4], ForeignError> {
        let w = body.get(*at..*at + 4).ok_or_else(|| {
            err(
                Place::Offset((base + *at) as u64),
                format!("the file ends inside the {what}"),
            )
        })?;
        *at += 4;
        Ok([w[0], w[1], w[2], w[3]])
    };
    let int = |at: &mut usize, what: &str| word(at, what).map(i32::from_be_bytes);
    let flt = |at: &mut usize, what: &str| word(at, what).map(f32::from_be_bytes);
    let dims = if v.ndim_given {
        let d = int(&mut at, "dimension")?;
        if !(1..=16).contains(&d) {
            return Err(err(
                Place::Offset(base as u64),
                format!("a dimension of {d}"),
            ));
        }
        d as usize + usize::from(v.homogeneous)
    } else {
        v.dims
    };
    let counts_at = (base + at) as u64;
    let nv = int(&mut at, "vertex count")?;
    let nf = int(&mut at, "face count")?;
    let _ne = int(&mut at, "edge count")?;
    let per_vertex = 4
        * (dims
            + if v.normal { 3 } else { 0 }
            + if v.colour { 4 } else { 0 }
            + if v.st { 2 } else { 0 });
    let left = (body.len() - at) as u64;
    if nv < 0 || nf < 0 || nv as u64 > left / per_vertex as u64 || nf as u64 > left / 8 {
        return Err(err(
            Place::Offset(counts_at),
            format!(
                "the counts ({nv} vertices, {nf} faces) cannot fit in the {left} bytes that follow"
            ),
        ));
    }
    let (nv, nf) = (nv as usize, nf as usize);
    let mut mesh = meshlight_ply::PlyMesh::default();
    mesh.positions.reserve(nv);
    let mut normals = v.normal.then(|| Vec::with_capacity(nv));
    let mut colours = v.colour.then(|| Vec::with_capacity(nv));
    let mut uvs = v.st.then(|| Vec::with_capacity(nv));
    for _ in 0..nv {
        let mut c = [0f32; 4];
        for d in 0..dims {
            let x = flt(&mut at, "vertices")?;
            if d < 3 || (v.homogeneous && d == dims - 1) {
                c[d.min(3)] = x;
            }
        }
        let mut p = [c[0], c[1], c[2]];
        if v.homogeneous {
            p = p.map(|x| x / c[3]);
        }
        mesh.positions.push(p);
        if let Some(n) = &mut normals {
            n.push([
                flt(&mut at, "normals")?,
                flt(&mut at, "normals")?,
                flt(&mut at, "normals")?,
            ]);
        }
        if let Some(cs) = &mut colours {
            let mut col = [0u8; 4];
            for x in &mut col {
                *x = unit_to_u8(flt(&mut at, "colours")?);
            }
            cs.push(col);
        }
        if let Some(t) = &mut uvs {
            t.push([flt(&mut at, "texture")?, flt(&mut at, "texture")?]);
        }
    }
    mesh.normals = normals;
    mesh.colors = colours;
    mesh.uvs = uvs;
    let mut offsets = Vec::with_capacity(nf + 1);
    offsets.push(0u32);
    let mut indices = Vec::with_capacity(3 * nf);
    let mut face_colors = Vec::new();
    let mut any_colour = false;
    for k in 0..nf {
        let face_at = (base + at) as u64;
        let n = int(&mut at, "faces")?;
        if n < 0 || n as usize > (body.len() - at) / 4 {
            return Err(err(
                Place::Offset(face_at),
                format!("face {k} declares {n} corners"),
            ));
        }
        for _ in 0..n {
            let i = int(&mut at, "faces")?;
            if i < 0 || i as usize >= nv {
                return Err(err(
                    Place::Offset(face_at),
                    format!("face {k} uses vertex {i}, and there are {nv}"),
                ));
            }
            indices.push(i as u32);
        }
        offsets.push(indices.len() as u32);
        let nc = int(&mut at, "faces")?;
        if !(0..=4).contains(&nc) {
            return Err(err(
                Place::Offset(face_at),
                format!("face {k} has {nc} colour values"),
            ));
        }
        let mut col = [255u8; 4];
        for c in col.iter_mut().take(nc as usize) {
            *c = unit_to_u8(flt(&mut at, "faces")?);
        }
        any_colour |= nc >= 3;
        face_colors.push(if nc >= 3 { col } else { [204, 204, 204, 255] });
    }
    mesh.face_colors = any_colour.then_some(face_colors);
    mesh.faces = faces(offsets, indices);
    let mut out = loaded(Format::Off, mesh);
    out.details.push(("off".into(), "binary".into()));
    Ok(out)
}
