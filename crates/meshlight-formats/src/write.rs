//! Writers of OBJ (with an MTL when the faces have colours), STL (binary,
//! or ascii) and OFF, from the mesh view. Floats are written in their
//! shortest form that reads back to the same bits (ryu), so positions
//! survive a round trip exactly.

use std::io::{self, Write};

use meshlight_ply::{Faces, PlyMesh};

use crate::Format;

/// How [`write_mesh`] writes a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// The format: OBJ, STL or OFF.
    pub format: Format,
    /// STL as text rather than binary (OBJ and OFF are always text).
    pub ascii: bool,
}

/// What [`write_mesh`] leaves out: the format has no place for it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Dropped {
    /// Per-vertex colours (STL).
    pub vertex_colours: bool,
    /// Normals (STL writes one per facet, computed; OFF keeps vertex ones).
    pub normals: bool,
    /// Texture coordinates (STL).
    pub uvs: bool,
    /// Face colours (ascii STL).
    pub face_colours: bool,
    /// Texture images (STL, OFF, and an OBJ without its MTL).
    pub textures: bool,
}

/// Where an OBJ's materials go (see [`write_mesh`]).
pub struct Mtl<'a> {
    /// The MTL's file name, which the OBJ's `mtllib` names.
    pub name: &'a str,
    /// Its bytes.
    pub out: &'a mut dyn Write,
    /// The file name of each of the mesh's texture images, for `map_Kd`
    /// (the caller writes the images beside the MTL); when it does not
    /// name every image, the textures are left out.
    pub textures: &'a [String],
}

fn float(buf: &mut ryu::Buffer, v: f32) -> &str {
    if v.is_finite() {
        // ryu writes 1.0 as "1.0": trim the ".0" readers do not need.
        let s = buf.format_finite(v);
        s.strip_suffix(".0").unwrap_or(s)
    } else if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

fn triple(w: &mut impl Write, buf: &mut ryu::Buffer, p: [f32; 3]) -> io::Result<()> {
    w.write_all(float(buf, p[0]).as_bytes())?;
    w.write_all(b" ")?;
    w.write_all(float(buf, p[1]).as_bytes())?;
    w.write_all(b" ")?;
    w.write_all(float(buf, p[2]).as_bytes())
}

fn pair(w: &mut impl Write, buf: &mut ryu::Buffer, p: [f32; 2]) -> io::Result<()> {
    w.write_all(float(buf, p[0]).as_bytes())?;
    w.write_all(b" ")?;
    w.write_all(float(buf, p[1]).as_bytes())
}

/// The faces as triangles: each polygon fanned from its first corner (the
/// pipeline tessellates properly before an STL is written).
fn triangles(faces: &Faces) -> Vec<([u32; 3], usize)> {
    (0..faces.len())
        .flat_map(|f| {
            let c = faces.face(f);
            (2..c.len()).map(move |k| ([c[0], c[k - 1], c[k]], f))
        })
        .collect()
}

/// The unit normal of a triangle (zero for a degenerate one).
fn normal(p: &[[f32; 3]], t: [u32; 3]) -> [f32; 3] {
    let [a, b, c] = t.map(|i| p[i as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 && len.is_finite() {
        n.map(|x| x / len)
    } else {
        [0.0; 3]
    }
}

/// Writes `mesh` as `options` say to `w`. For an OBJ whose faces have
/// colours or textures, the MTL goes to `mtl`: one material per distinct
/// (colour, texture) of the faces, named `c_RRGGBB` (or `c_RRGGBBAA`),
/// `c_RRGGBB_tK`, `tK` (a texture on faces without colours, `Kd 1 1 1`)
/// or `untextured` (the other faces then: the default grey). Returns what
/// the format had no place for.
///
/// # Errors
/// The writers' I/O errors.
pub fn write_mesh(
    mesh: &PlyMesh,
    options: WriteOptions,
    w: &mut dyn Write,
    mtl: Option<Mtl<'_>>,
) -> io::Result<Dropped> {
    match options.format {
        Format::Obj => write_obj(mesh, w, mtl),
        Format::Stl if options.ascii => write_stl_ascii(mesh, w),
        Format::Stl => write_stl_binary(mesh, w),
        Format::Off => write_off(mesh, w),
        Format::Ply | Format::Gltf => Err(io::Error::other(format!(
            "{} is not written here",
            options.format
        ))),
    }
}

fn material_name(c: [u8; 4]) -> String {
    if c[3] == 255 {
        format!("c_{:02x}{:02x}{:02x}", c[0], c[1], c[2])
    } else {
        format!("c_{:02x}{:02x}{:02x}{:02x}", c[0], c[1], c[2], c[3])
    }
}

/// An OBJ material: the faces' colour and texture.
type Material = (Option<[u8; 4]>, Option<u32>);

fn material_of(m: Material) -> String {
    match m {
        (Some(c), None) => material_name(c),
        (Some(c), Some(k)) => format!("{}_t{k}", material_name(c)),
        (None, Some(k)) => format!("t{k}"),
        (None, None) => "untextured".to_owned(),
    }
}

fn write_obj(mesh: &PlyMesh, w: &mut dyn Write, mtl: Option<Mtl<'_>>) -> io::Result<Dropped> {
    let mut w = io::BufWriter::with_capacity(1 << 20, w);
    let mut buf = ryu::Buffer::new();
    w.write_all(b"# written by meshlight\n")?;
    let face_colours = mesh.face_colors.as_deref();
    let mut dropped = Dropped::default();
    let names = mtl.as_ref().map_or(&[][..], |m| m.textures);
    let textured = !mesh.textures.is_empty()
        && mesh.uvs.is_some()
        && names.len() == mesh.textures.images.len();
    dropped.textures = !mesh.textures.is_empty() && !textured;
    let material = |f: usize| -> Material {
        (
            face_colours.and_then(|c| c.get(f).copied()),
            if textured {
                mesh.textures.of_face(f)
            } else {
                None
            },
        )
    };
    let with_materials = match (face_colours.is_some() || textured, mtl) {
        (true, Some(Mtl { name, out, .. })) => {
            writeln!(w, "mtllib {name}")?;
            let mut seen: Vec<Material> = (0..mesh.faces.len()).map(material).collect();
            seen.sort_unstable();
            seen.dedup();
            let mut m = io::BufWriter::new(out);
            m.write_all(b"# written by meshlight\n")?;
            for key in seen {
                writeln!(m, "newmtl {}", material_of(key))?;
                let kd = match key {
                    (Some(c), _) => [c[0], c[1], c[2]].map(|v| f32::from(v) / 255.0),
                    (None, Some(_)) => [1.0; 3],
                    (None, None) => [0.8; 3],
                };
                m.write_all(b"Kd ")?;
                triple(&mut m, &mut buf, kd)?;
                m.write_all(b"\n")?;
                if let (Some(c), _) = key
                    && c[3] != 255
                {
                    writeln!(m, "d {}", float(&mut buf, f32::from(c[3]) / 255.0))?;
                }
                if let (_, Some(k)) = key {
                    writeln!(m, "map_Kd {}", names[k as usize])?;
                }
            }
            m.flush()?;
            true
        }
        (true, None) => {
            dropped.face_colours = face_colours.is_some();
            false
        }
        (false, _) => false,
    };
    let colours = mesh.colors.as_deref();
    for (k, &p) in mesh.positions.iter().enumerate() {
        w.write_all(b"v ")?;
        triple(&mut w, &mut buf, p)?;
        if let Some(c) = colours {
            w.write_all(b" ")?;
            let c = c[k];
            triple(
                &mut w,
                &mut buf,
                [c[0], c[1], c[2]].map(|v| f32::from(v) / 255.0),
            )?;
        }
        w.write_all(b"\n")?;
    }
    if let Some(uvs) = &mesh.uvs {
        for t in uvs {
            w.write_all(b"vt ")?;
            pair(&mut w, &mut buf, *t)?;
            w.write_all(b"\n")?;
        }
    }
    if let Some(n) = &mesh.normals {
        for &v in n {
            w.write_all(b"vn ")?;
            triple(&mut w, &mut buf, v)?;
            w.write_all(b"\n")?;
        }
    }
    let (has_t, has_n) = (mesh.uvs.is_some(), mesh.normals.is_some());
    let mut current: Option<Material> = None;
    let mut ints = itoa::Buffer::new();
    let faces = &mesh.faces;
    let strips = mesh.strip_triangles.iter().map(|t| (t.as_slice(), None));
    let all = (0..faces.len())
        .map(|f| (faces.face(f), Some(f)))
        .chain(strips);
    for (corners, f) in all {
        if with_materials
            && let Some(f) = f
            && current != Some(material(f))
        {
            current = Some(material(f));
            writeln!(w, "usemtl {}", material_of(material(f)))?;
        }
        w.write_all(b"f")?;
        for &i in corners {
            let i = ints.format(u64::from(i) + 1).to_owned();
            w.write_all(b" ")?;
            w.write_all(i.as_bytes())?;
            match (has_t, has_n) {
                (true, true) => write!(w, "/{i}/{i}")?,
                (true, false) => write!(w, "/{i}")?,
                (false, true) => write!(w, "//{i}")?,
                (false, false) => {}
            }
        }
        w.write_all(b"\n")?;
    }
    w.flush()?;
    Ok(dropped)
}

fn stl_dropped(mesh: &PlyMesh) -> Dropped {
    Dropped {
        vertex_colours: mesh.colors.is_some(),
        normals: mesh.normals.is_some(),
        uvs: mesh.uvs.is_some(),
        face_colours: false,
        textures: !mesh.textures.is_empty(),
    }
}

fn all_triangles(mesh: &PlyMesh) -> Vec<([u32; 3], Option<usize>)> {
    triangles(&mesh.faces)
        .into_iter()
        .map(|(t, f)| (t, Some(f)))
        .chain(mesh.strip_triangles.iter().map(|&t| (t, None)))
        .collect()
}

fn write_stl_binary(mesh: &PlyMesh, w: &mut dyn Write) -> io::Result<Dropped> {
    let tris = all_triangles(mesh);
    let n = u32::try_from(tris.len())
        .map_err(|_| io::Error::other("more triangles than a binary STL can count"))?;
    let mut w = io::BufWriter::with_capacity(1 << 20, w);
    // Not "solid": readers that trust the first word would take it for ascii.
    let mut head = [b' '; 80];
    let text = b"binary STL written by meshlight";
    head[..text.len()].copy_from_slice(text);
    w.write_all(&head)?;
    w.write_all(&n.to_le_bytes())?;
    let p = &mesh.positions;
    let fc = mesh.face_colors.as_deref();
    let mut rec = [0u8; 50];
    for (t, f) in tris {
        let mut at = 0;
        for v in std::iter::once(normal(p, t)).chain(t.map(|i| p[i as usize])) {
            for c in v {
                rec[at..at + 4].copy_from_slice(&c.to_le_bytes());
                at += 4;
            }
        }
        // VisCAM / SolidView colour: bit 15, then red, green, blue in 5 bits.
        let attr = match (fc, f) {
            (Some(fc), Some(f)) => {
                let c = fc[f];
                let five = |v: u8| (u16::from(v) * 31 + 127) / 255;
                0x8000 | five(c[0]) << 10 | five(c[1]) << 5 | five(c[2])
            }
            _ => 0,
        };
        rec[48..50].copy_from_slice(&attr.to_le_bytes());
        w.write_all(&rec)?;
    }
    w.flush()?;
    Ok(stl_dropped(mesh))
}

fn write_stl_ascii(mesh: &PlyMesh, w: &mut dyn Write) -> io::Result<Dropped> {
    let mut w = io::BufWriter::with_capacity(1 << 20, w);
    let mut buf = ryu::Buffer::new();
    let p = &mesh.positions;
    w.write_all(b"solid meshlight\n")?;
    for (t, _) in all_triangles(mesh) {
        w.write_all(b"  facet normal ")?;
        triple(&mut w, &mut buf, normal(p, t))?;
        w.write_all(b"\n    outer loop\n")?;
        for i in t {
            w.write_all(b"      vertex ")?;
            triple(&mut w, &mut buf, p[i as usize])?;
            w.write_all(b"\n")?;
        }
        w.write_all(b"    endloop\n  endfacet\n")?;
    }
    w.write_all(b"endsolid meshlight\n")?;
    w.flush()?;
    let mut d = stl_dropped(mesh);
    d.face_colours = mesh.face_colors.is_some();
    Ok(d)
}

fn write_off(mesh: &PlyMesh, w: &mut dyn Write) -> io::Result<Dropped> {
    let mut w = io::BufWriter::with_capacity(1 << 20, w);
    let mut buf = ryu::Buffer::new();
    let (n, c, t) = (&mesh.normals, &mesh.colors, &mesh.uvs);
    let keyword = format!(
        "{}{}{}OFF",
        if t.is_some() { "ST" } else { "" },
        if c.is_some() { "C" } else { "" },
        if n.is_some() { "N" } else { "" }
    );
    let faces = mesh.faces.len() + mesh.strip_triangles.len();
    writeln!(
        w,
        "{keyword}\n# written by meshlight\n{} {faces} 0",
        mesh.positions.len()
    )?;
    for (k, &p) in mesh.positions.iter().enumerate() {
        triple(&mut w, &mut buf, p)?;
        if let Some(n) = n {
            w.write_all(b" ")?;
            triple(&mut w, &mut buf, n[k])?;
        }
        if let Some(c) = c {
            let c = c[k];
            write!(w, " {} {} {} {}", c[0], c[1], c[2], c[3])?;
        }
        if let Some(t) = t {
            w.write_all(b" ")?;
            pair(&mut w, &mut buf, t[k])?;
        }
        w.write_all(b"\n")?;
    }
    let fc = mesh.face_colors.as_deref();
    let mut ints = itoa::Buffer::new();
    for f in 0..mesh.faces.len() {
        let corners = mesh.faces.face(f);
        w.write_all(ints.format(corners.len()).as_bytes())?;
        for &i in corners {
            w.write_all(b" ")?;
            w.write_all(ints.format(i).as_bytes())?;
        }
        if let Some(fc) = fc {
            let c = fc[f];
            write!(w, " {} {} {} {}", c[0], c[1], c[2], c[3])?;
        }
        w.write_all(b"\n")?;
    }
    for t in &mesh.strip_triangles {
        writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
    }
    w.flush()?;
    Ok(Dropped {
        textures: !mesh.textures.is_empty(),
        ..Dropped::default()
    })
}
