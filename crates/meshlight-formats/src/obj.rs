//! Wavefront OBJ through the `tobj` crate: `v` (with optional r g b), `vn`,
//! `vt`, `f` with negative indices and n-gons (kept as polygons, to be
//! tessellated like PLY's), `o` / `g`, `usemtl`, and `mtllib` read through
//! the side-file reader. A material's Kd gives its faces their colour.
//!
//! tobj's errors name no line, so on an error the reader looks for the
//! first line that shows it.

use std::io::Cursor;
use std::path::Path;

use crate::{ForeignError, Format, Loaded, Place, SideFiles, empty_mesh, loaded, unit_to_u8};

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

pub(crate) fn read(bytes: &[u8], side: SideFiles<'_>) -> Result<Loaded, ForeignError> {
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let missing = std::cell::RefCell::new(Vec::<String>::new());
    let loader = |p: &Path| -> tobj::MTLLoadResult {
        let name = p.to_string_lossy();
        match side(&name) {
            Ok(b) => tobj::load_mtl_buf(&mut Cursor::new(text_of(&b).as_bytes())),
            Err(e) => {
                missing
                    .borrow_mut()
                    .push(format!("material library {name}: {e}"));
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    };
    let text = without_lines_and_points(text_of(bytes));
    let bytes: &[u8] = text.as_bytes();
    let result = match tobj::load_obj_buf(&mut Cursor::new(bytes), &options, loader) {
        // `usemtl` without a name (Blender writes one for an unnamed
        // material): read again without those lines.
        Err(tobj::LoadError::MaterialParseError) => {
            let kept: Vec<&str> = text.lines().filter(|l| l.trim() != "usemtl").collect();
            tobj::load_obj_buf(&mut Cursor::new(kept.join("\n")), &options, loader)
        }
        other => other,
    };
    let (models, materials) = result.map_err(|e| locate(bytes, e))?;
    let mut notes = missing.into_inner();
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            if notes.is_empty() {
                notes.push(format!("its material library could not be read: {e}"));
            }
            Vec::new()
        }
    };
    let mut mesh = empty_mesh();
    let total: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
    mesh.positions.reserve(total);
    let all = |f: &dyn Fn(&tobj::Mesh) -> bool| models.iter().all(|m| f(&m.mesh));
    let with_normals = all(&|m| m.normals.len() == m.positions.len());
    let with_uvs = all(&|m| m.texcoords.len() / 2 == m.positions.len() / 3);
    let with_colours = all(&|m| m.vertex_color.len() == m.positions.len());
    let mut normals = with_normals.then(Vec::new);
    let mut uvs = with_uvs.then(Vec::new);
    let mut colours = with_colours.then(Vec::new);
    let mut offsets = vec![0u32];
    let mut indices = Vec::new();
    let mut face_materials: Vec<Option<usize>> = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        mesh.positions
            .extend(m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        if let Some(n) = &mut normals {
            n.extend(m.normals.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        }
        if let Some(t) = &mut uvs {
            t.extend(m.texcoords.chunks_exact(2).map(|p| [p[0], p[1]]));
        }
        if let Some(c) = &mut colours {
            c.extend(
                m.vertex_color
                    .chunks_exact(3)
                    .map(|p| [unit_to_u8(p[0]), unit_to_u8(p[1]), unit_to_u8(p[2]), 255]),
            );
        }
        let faces_before = offsets.len() - 1;
        if m.face_arities.is_empty() {
            for t in m.indices.chunks_exact(3) {
                indices.extend(t.iter().map(|&i| i + base));
                offsets.push(indices.len() as u32);
            }
        } else {
            let mut at = 0usize;
            for &n in &m.face_arities {
                let n = n as usize;
                indices.extend(m.indices[at..at + n].iter().map(|&i| i + base));
                at += n;
                offsets.push(indices.len() as u32);
            }
        }
        face_materials.extend(std::iter::repeat_n(
            m.material_id,
            offsets.len() - 1 - faces_before,
        ));
    }
    let dropped_normals = !with_normals && models.iter().any(|m| !m.mesh.normals.is_empty());
    if dropped_normals {
        notes.push("only some faces give normals (vn); the normals are computed".into());
    }
    mesh.normals = normals.filter(|n| !n.is_empty());
    mesh.uvs = uvs.filter(|n| !n.is_empty());
    mesh.colors = colours.filter(|n| !n.is_empty());
    // A material's Kd colours its faces.
    let kd: Vec<Option<[u8; 4]>> = materials
        .iter()
        .map(|m| {
            m.diffuse
                .map(|d| [unit_to_u8(d[0]), unit_to_u8(d[1]), unit_to_u8(d[2]), 255])
        })
        .collect();
    if face_materials
        .iter()
        .any(|m| m.and_then(|i| kd.get(i).copied().flatten()).is_some())
    {
        mesh.face_colors = Some(
            face_materials
                .iter()
                .map(|m| {
                    m.and_then(|i| kd.get(i).copied().flatten())
                        .unwrap_or([204, 204, 204, 255])
                })
                .collect(),
        );
    }
    mesh.faces = crate::off::faces(offsets, indices);
    if mesh.faces.is_empty() {
        // A point cloud: tobj keeps only the vertices faces use.
        points(bytes, &mut mesh)?;
        if mesh.positions.is_empty() {
            // Nothing at all (tobj reads any text as an empty OBJ).
            return Err(err(Place::File, "no vertex and no face"));
        }
    }
    let mut out = loaded(Format::Obj, mesh);
    out.notes = notes;
    let names: Vec<&str> = models
        .iter()
        .map(|m| m.name.as_str())
        .filter(|n| !n.is_empty() && *n != "unnamed_object")
        .collect();
    if !names.is_empty() {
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

/// The text without its `l` (polyline) and `p` (point) statements, which
/// tobj reads as faces when it does not triangulate (copied only when
/// there are some).
fn without_lines_and_points(text: std::borrow::Cow<'_, str>) -> std::borrow::Cow<'_, str> {
    let is_other = |l: &str| {
        let l = l.trim_start();
        l.starts_with("l ") || l.starts_with("p ") || l.starts_with("l\t") || l.starts_with("p\t")
    };
    if !text.lines().any(is_other) {
        return text;
    }
    let mut kept = String::with_capacity(text.len());
    for l in text.lines().filter(|l| !is_other(l)) {
        kept.push_str(l);
        kept.push('\n');
    }
    kept.into()
}

/// The `v` lines as points (with their colours when every one has them),
/// for a file without faces.
fn points(bytes: &[u8], mesh: &mut meshlight_ply::PlyMesh) -> Result<(), ForeignError> {
    let mut colours = Vec::new();
    for (k, line) in bytes.split(|&c| c == b'\n').enumerate() {
        let line = crate::trim_start(line);
        if !line.starts_with(b"v ") && !line.starts_with(b"v\t") {
            continue;
        }
        let words: Vec<&[u8]> = line[2..]
            .split(|c| c.is_ascii_whitespace())
            .filter(|w| !w.is_empty())
            .collect();
        let mut n = [0f32; 6];
        for (i, w) in words.iter().take(6).enumerate() {
            n[i] = fast_float2::parse(w).map_err(|_| {
                err(
                    Place::Line(k as u64 + 1),
                    format!("`{}` is not a number", String::from_utf8_lossy(w)),
                )
            })?;
        }
        if words.len() < 3 {
            return Err(err(
                Place::Line(k as u64 + 1),
                "a vertex with fewer than 3 coordinates",
            ));
        }
        mesh.positions.push([n[0], n[1], n[2]]);
        if words.len() >= 6 {
            colours.push([unit_to_u8(n[3]), unit_to_u8(n[4]), unit_to_u8(n[5]), 255]);
        }
    }
    mesh.normals = None;
    mesh.uvs = None;
    mesh.colors = (!colours.is_empty() && colours.len() == mesh.positions.len()).then_some(colours);
    Ok(())
}

/// Up to 8 names, then how many more.
pub(crate) fn list(names: &[&str]) -> String {
    let mut s = names.iter().take(8).copied().collect::<Vec<_>>().join(", ");
    if names.len() > 8 {
        s.push_str(&format!(" and {} more", names.len() - 8));
    }
    s
}

/// The error tobj gave, at the first line that shows it.
fn locate(bytes: &[u8], e: tobj::LoadError) -> ForeignError {
    use tobj::LoadError as E;
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    let lines = bytes.split(|&c| c == b'\n').enumerate();
    let parses = |words: &[&[u8]], n: usize| {
        words.len() > n
            && words[1..=n]
                .iter()
                .all(|w| fast_float2::parse::<f32, _>(w).is_ok())
    };
    let in_range = |w: &[u8], count: i64| -> bool {
        let Ok(i) = std::str::from_utf8(w).unwrap_or("x").parse::<i64>() else {
            return false;
        };
        (i > 0 && i <= count) || (i < 0 && -i <= count)
    };
    let mut found = None;
    for (k, line) in lines {
        let line = match memchr::memchr(b'#', line) {
            Some(h) => &line[..h],
            None => line,
        };
        let words: Vec<&[u8]> = line
            .split(|c| c.is_ascii_whitespace())
            .filter(|w| !w.is_empty())
            .collect();
        let Some(&word) = words.first() else { continue };
        let bad = match word {
            b"v" => {
                v += 1;
                matches!(e, E::PositionParseError | E::ColorParseError) && !parses(&words, 3)
            }
            b"vt" => {
                vt += 1;
                matches!(e, E::TexcoordParseError) && !parses(&words, 1)
            }
            b"vn" => {
                vn += 1;
                matches!(e, E::NormalParseError) && !parses(&words, 3)
            }
            b"f" => words[1..].iter().any(|c| {
                let mut parts = c.split(|&b| b == b'/');
                let pos = parts.next().unwrap_or_default();
                let tex = parts.next().unwrap_or_default();
                let nor = parts.next().unwrap_or_default();
                match e {
                    E::FaceVertexOutOfBounds => !in_range(pos, v),
                    E::FaceTexCoordOutOfBounds => !tex.is_empty() && !in_range(tex, vt),
                    E::FaceNormalOutOfBounds => !nor.is_empty() && !in_range(nor, vn),
                    E::FaceParseError | E::InvalidPolygon => {
                        words.len() < 4 || !in_range(pos, i64::MAX)
                    }
                    _ => false,
                }
            }),
            _ => false,
        };
        if bad {
            found = Some(k as u64 + 1);
            break;
        }
    }
    let what = match e {
        E::FaceVertexOutOfBounds => "a face uses a vertex that does not exist".to_string(),
        E::FaceTexCoordOutOfBounds => {
            "a face uses a texture coordinate that does not exist".to_string()
        }
        E::FaceNormalOutOfBounds => "a face uses a normal that does not exist".to_string(),
        other => other.to_string(),
    };
    err(found.map_or(Place::File, Place::Line), what)
}
