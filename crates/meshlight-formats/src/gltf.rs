//! glTF 2.0, as `.gltf` (JSON with external or base64 buffers) or `.glb`,
//! through the `gltf` crate without its importer: the buffers are found
//! here (the GLB's binary chunk, a `data:` URI, or a file beside the
//! model through the side-file reader), so a browser can pass its files.
//!
//! The triangles of every mesh of the default scene (or the first) are
//! taken with their nodes' transforms: positions by the world matrix,
//! normals by its inverse transpose, and the winding turned where the
//! matrix mirrors. Indices, NORMAL, COLOR_0 and TEXCOORD_0 are read, and a
//! material's baseColorFactor colours its faces. Point primitives are a
//! point cloud; lines are left out, as are animations, skins and cameras,
//! each with a note. A file that
//! requires an extension meshlight cannot draw without (Draco or meshopt
//! compression, quantised attributes, other image codecs) is refused by
//! name.

use std::borrow::Cow;

use base64::Engine as _;
use glam::{Mat3, Mat4, Vec3};
use meshlight_ply::Faces;
use rayon::prelude::*;

use crate::{ForeignError, Format, Loaded, Place, SideFiles, loaded, unit_to_u8};

/// Required extensions that only change the look: the model is drawn
/// without them, with a note.
const LOOKS_ONLY: &[&str] = &[
    "KHR_materials_unlit",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_emissive_strength",
    "KHR_materials_volume",
    "KHR_materials_specular",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "KHR_materials_variants",
    "KHR_texture_transform",
    "KHR_lights_punctual",
];

/// The most node instances a scene may expand to (a node graph that
/// shares children can grow exponentially).
const MAX_INSTANCES: usize = 1 << 20;

fn err(place: Place, message: impl Into<String>) -> ForeignError {
    ForeignError::new(Format::Gltf, place, message)
}

/// Whether `start` is a glTF JSON document (an object with an "asset").
pub(crate) fn is_gltf_json(start: &[u8]) -> bool {
    start.first() == Some(&b'{')
        && memchr::memmem::find(&start[..start.len().min(1 << 16)], b"\"asset\"").is_some()
}

/// A document's JSON, and its binary chunk if any.
type Chunks<'a> = (Cow<'a, [u8]>, Option<Cow<'a, [u8]>>);

/// A document's JSON and binary chunk: a GLB container split, or the bytes
/// themselves as the JSON of a `.gltf`.
fn chunks(bytes: &[u8]) -> Result<Chunks<'_>, ForeignError> {
    if !bytes.starts_with(b"glTF") {
        return Ok((Cow::Borrowed(bytes), None));
    }
    // The header's length, checked here: gltf 1.4.1 subtracts the header's
    // 12 bytes from it unchecked.
    let declared = bytes
        .get(8..12)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    match declared {
        None => {
            return Err(err(
                Place::Offset(bytes.len() as u64),
                "the file ends inside the 12-byte GLB header",
            ));
        }
        Some(n) if n < 12 => {
            return Err(err(
                Place::Offset(8),
                format!("the GLB header declares {n} bytes, fewer than the header's own 12"),
            ));
        }
        Some(_) => {}
    }
    let glb = gltf::binary::Glb::from_slice(bytes)
        .map_err(|e| err(Place::Offset(0), format!("not a GLB container: {e}")))?;
    Ok((glb.json, glb.bin))
}

pub(crate) fn read(bytes: &[u8], side: SideFiles<'_>) -> Result<Loaded, ForeignError> {
    if bytes.starts_with(b"glTF") && bytes.get(4..8) == Some(&1u32.to_le_bytes()[..]) {
        return Err(err(
            Place::Offset(4),
            "a glTF 1.0 binary file (only glTF 2.0 is read)",
        ));
    }
    let (json, bin) = chunks(bytes)?;
    let mut root: gltf::json::Root = gltf::json::deserialize::from_slice(&json).map_err(|e| {
        // glTF 1.0 has maps where 2.0 has arrays: say which it is.
        if let Ok(v) = serde_json::from_slice::<serde_json::Value>(&json) {
            match v["asset"]["version"].as_str() {
                Some(version) if !version.starts_with("2.") => {
                    return err(
                        Place::File,
                        format!("glTF {version} (only glTF 2.0 is read)"),
                    );
                }
                // Old glTF 1.0 files give no version, and maps for meshes.
                None if v["meshes"].is_object() => {
                    return err(
                        Place::File,
                        "glTF 1.0 (its meshes are a map; only glTF 2.0 is read)",
                    );
                }
                _ => {}
            }
        }
        let place = if bytes.starts_with(b"glTF") {
            Place::Offset(20)
        } else {
            Place::Line(e.line() as u64)
        };
        err(place, format!("the JSON is not a glTF document: {e}"))
    })?;
    let mut notes = Vec::new();
    let mut left_out = Vec::new();
    let mut refused = Vec::new();
    // Extensions used but not required change the look alone too: said
    // all the same (a texture transform ignored moves the texture).
    for x in &root.extensions_used {
        if LOOKS_ONLY.contains(&x.as_str()) && !root.extensions_required.contains(x) {
            left_out.push(format!("it uses {x}, which is not drawn"));
        }
    }
    root.extensions_required.retain(|x| {
        if LOOKS_ONLY.contains(&x.as_str()) {
            left_out.push(format!("it requires {x}, which is not drawn"));
            false
        } else {
            refused.push(x.clone());
            true
        }
    });
    if !refused.is_empty() {
        return Err(err(
            Place::File,
            format!(
                "it requires {}, which meshlight cannot read (export without it)",
                refused.join(", ")
            ),
        ));
    }
    if !root.asset.version.starts_with("2.") {
        return Err(err(
            Place::File,
            format!("glTF {} (only glTF 2.0 is read)", root.asset.version),
        ));
    }
    // A primitive's POSITION accessor out of range panics gltf-json's own
    // validation (it indexes the accessors unchecked, in 1.4.1): said here
    // first, with the place.
    for (mi, m) in root.meshes.iter().enumerate() {
        for (pi, p) in m.primitives.iter().enumerate() {
            for acc in p.attributes.values() {
                if acc.value() >= root.accessors.len() {
                    return Err(err(
                        Place::File,
                        format!(
                            "mesh {mi} primitive {pi} uses accessor {}, of {} accessors",
                            acc.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    // An image must name its bytes: a buffer view in range (whose image
    // needs no MIME type here, the bytes say what they are) or a URI.
    // gltf 1.4.1 unwraps both unchecked.
    let views = root.buffer_views.len();
    for (i, image) in root.images.iter_mut().enumerate() {
        match (&image.buffer_view, &image.uri) {
            (Some(v), _) if v.value() >= views => {
                return Err(err(
                    Place::File,
                    format!(
                        "image {i} uses buffer view {}, of {views} buffer views",
                        v.value()
                    ),
                ));
            }
            (Some(_), _) => {
                image.mime_type.get_or_insert_with(|| {
                    gltf::json::image::MimeType("application/octet-stream".into())
                });
            }
            (None, None) => {
                return Err(err(
                    Place::File,
                    format!("image {i} has neither a buffer view nor a URI"),
                ));
            }
            (None, Some(_)) => {}
        }
    }
    // POSITION must give its min and max, which nothing here needs: an
    // exporter that leaves them out is forgiven (the validation would not).
    let mut filled = 0;
    for m in &root.meshes {
        for p in &m.primitives {
            for (sem, acc) in &p.attributes {
                if *sem == gltf::json::validation::Checked::Valid(gltf::Semantic::Positions)
                    && let Some(a) = root.accessors.get(acc.value())
                    && (a.min.is_none() || a.max.is_none())
                {
                    filled += 1;
                }
            }
        }
    }
    if filled > 0 {
        let used: Vec<usize> = root
            .meshes
            .iter()
            .flat_map(|m| &m.primitives)
            .flat_map(|p| &p.attributes)
            .filter(|(sem, _)| {
                **sem == gltf::json::validation::Checked::Valid(gltf::Semantic::Positions)
            })
            .map(|(_, a)| a.value())
            .collect();
        for i in used {
            if let Some(a) = root.accessors.get_mut(i) {
                let zero = gltf::json::Value::from(vec![0.0f32; 3]);
                a.min.get_or_insert_with(|| zero.clone());
                a.max.get_or_insert(zero);
            }
        }
        notes.push(format!(
            "{filled} POSITION accessors without min and max (read all the same)"
        ));
    }
    let doc = gltf::Document::from_json(root).map_err(|e| err(Place::File, e.to_string()))?;
    let buffers = buffers(&doc, bin.as_deref(), side)?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| err(Place::File, "the file has no scene"))?;
    // The node instances of the scene, with their world matrices.
    let mut instances: Vec<(gltf::Node<'_>, Mat4)> = Vec::new();
    let mut path: Vec<usize> = Vec::new();
    for node in scene.nodes() {
        walk(node, Mat4::IDENTITY, &mut path, &mut instances)?;
    }
    let mut mesh = meshlight_ply::PlyMesh::default();
    let mut indices: Vec<u32> = Vec::new();
    let mut normals: Vec<[f32; 3]> = Vec::new();
    let mut uvs: Vec<[f32; 2]> = Vec::new();
    let mut prims: Vec<Prim> = Vec::new();
    let (mut all_normals, mut any_uvs, mut any_colour, mut any_factor) =
        (true, false, false, false);
    // Per triangle, its base colour texture (an index into `images`), and
    // each glTF image's, once read.
    let mut images: Vec<std::sync::Arc<meshlight_ply::TextureImage>> = Vec::new();
    let mut read_images: Vec<(usize, Option<u32>)> = Vec::new();
    let (mut skipped_modes, mut primitives, mut textured) = (0usize, 0usize, 0usize);
    let mut points = 0usize;
    for (node, world) in &instances {
        let Some(m) = node.mesh() else { continue };
        let mirror = world.determinant() < 0.0;
        let normal_matrix = Mat3::from_mat4(*world).inverse().transpose();
        for prim in m.primitives() {
            use gltf::mesh::Mode;
            let mode = prim.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan | Mode::Points
            ) {
                skipped_modes += 1;
                continue;
            }
            primitives += 1;
            check_accessors(&prim, m.index())?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.as_ref()));
            let Some(pos) = reader.read_positions() else {
                notes.push(format!(
                    "a primitive of mesh {} has no POSITION; left out",
                    m.index()
                ));
                continue;
            };
            let base = mesh.positions.len();
            let identity = *world == Mat4::IDENTITY;
            // Packed float accessors are copied whole (and transformed on
            // all cores); anything else goes through the gltf reader.
            let attribute =
                |sem: gltf::Semantic| prim.get(&sem).and_then(|a| packed_f32(&a, &buffers));
            match attribute(gltf::Semantic::Positions).filter(|v| v.len() % 3 == 0) {
                Some(v) => {
                    let at = mesh.positions.len();
                    append(&mut mesh.positions, v);
                    if !identity {
                        mesh.positions[at..].par_iter_mut().for_each(|p| {
                            *p = world.transform_point3(Vec3::from(*p)).to_array();
                        });
                    }
                }
                None => mesh
                    .positions
                    .extend(pos.map(|p| world.transform_point3(Vec3::from(p)).to_array())),
            }
            let count = mesh.positions.len() - base;
            if all_normals {
                match attribute(gltf::Semantic::Normals).filter(|v| v.len() == 3 * count) {
                    Some(v) => {
                        let at = normals.len();
                        append(&mut normals, v);
                        // The file's normals are normalised when the mesh is
                        // prepared; a node's transform is applied here.
                        if !identity {
                            normals[at..].par_iter_mut().for_each(|n| {
                                *n = (normal_matrix * Vec3::from(*n))
                                    .normalize_or_zero()
                                    .to_array();
                            });
                        }
                    }
                    None => match reader.read_normals() {
                        Some(n) => normals.extend(n.map(|v| {
                            (normal_matrix * Vec3::from(v))
                                .normalize_or_zero()
                                .to_array()
                        })),
                        None => all_normals = false,
                    },
                }
            }
            // Texture coordinates where any primitive has them; (0, 0)
            // for the others.
            let t0 = gltf::Semantic::TexCoords(0);
            let fill_uvs = |uvs: &mut Vec<[f32; 2]>| uvs.resize(mesh.positions.len(), [0.0; 2]);
            match attribute(t0.clone()).filter(|v| v.len() == 2 * count) {
                Some(v) => {
                    uvs.resize(base, [0.0; 2]);
                    uvs.extend_from_slice(bytemuck::cast_slice(&v));
                    any_uvs = true;
                }
                None => match reader.read_tex_coords(0) {
                    Some(t) => {
                        uvs.resize(base, [0.0; 2]);
                        uvs.extend(t.into_f32());
                        any_uvs = true;
                        fill_uvs(&mut uvs);
                    }
                    None if any_uvs => fill_uvs(&mut uvs),
                    None => {}
                },
            }
            let material = prim.material();
            let pbr = material.pbr_metallic_roughness();
            let factor = pbr.base_color_factor();
            let texture = match pbr.base_color_texture() {
                Some(info) if reader.read_tex_coords(0).is_some() => {
                    textured += 1;
                    if info.tex_coord() != 0 {
                        left_out.push(format!(
                            "a base colour texture reads TEXCOORD_{}; TEXCOORD_0 is used",
                            info.tex_coord()
                        ));
                    }
                    let image = info.texture().source();
                    match read_images.iter().find(|(i, _)| *i == image.index()) {
                        Some((_, k)) => *k,
                        None => {
                            let k = image_of(&image, &buffers, side, &mut notes).map(|t| {
                                images.push(t);
                                images.len() as u32 - 1
                            });
                            read_images.push((image.index(), k));
                            k
                        }
                    }
                }
                _ => None,
            };
            let factor_u8 = factor.map(unit_to_u8);
            // Vertex colours (COLOR_0 times the factor) are kept per
            // primitive and laid out at the end, if any primitive has them.
            let colour_data: Option<Vec<[u8; 4]>> = reader.read_colors(0).map(|c| {
                any_colour = true;
                c.into_rgba_f32()
                    .map(|c| [0, 1, 2, 3].map(|k| unit_to_u8(c[k] * factor[k])))
                    .collect()
            });
            any_factor |= factor != [1.0; 4];
            // The primitive's triangles, in its vertex numbers.
            let local: Vec<u32> = match prim.indices().and_then(|a| packed_u32(&a, &buffers)) {
                Some(i) => i,
                None => match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..count as u32).collect(),
                },
            };
            // The largest index, by chunks on all cores (a plain max
            // vectorises; a search that may stop early does not).
            let largest = local
                .par_chunks(1 << 16)
                .map(|c| c.iter().copied().max().unwrap_or(0))
                .max()
                .unwrap_or(0);
            if !local.is_empty() && largest as usize >= count {
                let bad = largest;
                return Err(err(
                    Place::File,
                    format!(
                        "mesh {} uses vertex {bad} of a primitive with {count} vertices",
                        m.index()
                    ),
                ));
            }
            let mut tris: Vec<[u32; 3]> = match mode {
                Mode::Points => {
                    points += count;
                    Vec::new()
                }
                Mode::Triangles => {
                    let mut local = local;
                    local.truncate(local.len() / 3 * 3);
                    // Moved when the allocation holds whole triangles.
                    bytemuck::allocation::try_cast_vec(local).unwrap_or_else(|(_, v)| {
                        v.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
                    })
                }
                Mode::TriangleStrip => (2..local.len())
                    .map(|k| {
                        if k % 2 == 0 {
                            [local[k - 2], local[k - 1], local[k]]
                        } else {
                            [local[k - 1], local[k - 2], local[k]]
                        }
                    })
                    .collect(),
                _ => (2..local.len())
                    .map(|k| [local[0], local[k - 1], local[k]])
                    .collect(),
            };
            if mirror {
                tris.par_iter_mut().for_each(|t| t.swap(1, 2));
            }
            let first = indices.len() / 3;
            let ntris = tris.len();
            let at = indices.len();
            if indices.is_empty() {
                // The first primitive's triangles are the index list, moved.
                indices = bytemuck::allocation::cast_vec(tris);
            } else {
                indices.extend_from_slice(bytemuck::cast_slice(&tris));
            }
            if base > 0 {
                indices[at..].par_iter_mut().for_each(|i| *i += base as u32);
            }
            prims.push(Prim {
                vertices: base..base + count,
                triangles: first..first + ntris,
                factor: factor_u8,
                texture,
                colours: colour_data,
            });
        }
    }
    if mesh.positions.is_empty() {
        return Err(err(
            Place::File,
            "the scene holds no triangles and no points",
        ));
    }
    if !indices.is_empty() && points > 0 {
        left_out.push(format!(
            "{points} vertices of point primitives are drawn only as the mesh's vertices"
        ));
    }
    mesh.normals = all_normals.then_some(normals);
    mesh.uvs = any_uvs.then_some(uvs);
    let triangles = indices.len() / 3;
    // Per face (or vertex), each primitive's value over its range.
    fn spread<T: Copy + Send + Sync>(
        len: usize,
        fill: T,
        prims: &[Prim],
        range: impl Fn(&Prim) -> std::ops::Range<usize>,
        value: impl Fn(&Prim) -> T,
    ) -> Vec<T> {
        let mut out = vec![fill; len];
        for p in prims {
            out[range(p)].fill(value(p));
        }
        out
    }
    if !images.is_empty() && triangles > 0 {
        mesh.textures = meshlight_ply::Textures {
            images,
            per_face: Some(spread(
                triangles,
                meshlight_ply::Textures::NONE,
                &prims,
                |p| p.triangles.clone(),
                |p| p.texture.unwrap_or(meshlight_ply::Textures::NONE),
            )),
            corner_uvs: None,
        };
    }
    // Vertex colours where the file has COLOR_0; else a material's colour
    // colours its faces (a white or absent material leaves the default).
    if any_colour {
        let mut colours = vec![[255u8; 4]; mesh.positions.len()];
        for p in &prims {
            match &p.colours {
                Some(c) if c.len() == p.vertices.len() => {
                    colours[p.vertices.clone()].copy_from_slice(c)
                }
                _ => colours[p.vertices.clone()].fill(p.factor),
            }
        }
        mesh.colors = Some(colours);
    } else if any_factor {
        mesh.face_colors = Some(spread(
            triangles,
            [255; 4],
            &prims,
            |p| p.triangles.clone(),
            |p| p.factor,
        ));
    }
    mesh.faces = Faces::Triangles { indices };
    if skipped_modes > 0 {
        left_out.push(format!("{skipped_modes} primitives of lines left out"));
    }
    let left: Vec<String> = [
        (doc.animations().count(), "animations"),
        (doc.skins().count(), "skins"),
        (doc.cameras().count(), "cameras"),
    ]
    .into_iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{n} {what}"))
    .collect();
    if !left.is_empty() {
        left_out.push(format!("left out: {}", left.join(", ")));
    }
    let mut out = loaded(Format::Gltf, mesh);
    out.notes = notes;
    out.left_out = left_out;
    if textured > 0 {
        let n = read_images.iter().filter(|(_, k)| k.is_some()).count();
        out.details.push((
            "textured".into(),
            format!("{textured} primitives, {n} images"),
        ));
    }
    out.details.push((
        "container".into(),
        if bin.is_some() || bytes.starts_with(b"glTF") {
            "GLB"
        } else {
            "JSON"
        }
        .into(),
    ));
    out.details.push((
        "scene".into(),
        format!(
            "{} ({} node instances, {} triangle primitives)",
            scene.name().unwrap_or("unnamed"),
            instances.len(),
            primitives
        ),
    ));
    out.details
        .push(("meshes".into(), doc.meshes().count().to_string()));
    let materials: Vec<String> = doc
        .materials()
        .map(|m| m.name().unwrap_or("unnamed").to_owned())
        .collect();
    if !materials.is_empty() {
        let names: Vec<&str> = materials.iter().map(String::as_str).collect();
        out.details
            .push(("materials".into(), crate::obj::list(&names)));
    }
    if doc.textures().count() > 0 {
        out.details
            .push(("textures".into(), doc.textures().count().to_string()));
    }
    Ok(out)
}

/// Adds `node` and its descendants with their world matrices; a node that
/// is its own ancestor is an error.
fn walk<'a>(
    node: gltf::Node<'a>,
    parent: Mat4,
    path: &mut Vec<usize>,
    out: &mut Vec<(gltf::Node<'a>, Mat4)>,
) -> Result<(), ForeignError> {
    if path.contains(&node.index()) {
        return Err(err(
            Place::File,
            format!(
                "node {} is its own ancestor (the node graph has a cycle)",
                node.index()
            ),
        ));
    }
    if out.len() >= MAX_INSTANCES {
        return Err(err(
            Place::File,
            format!("the scene expands to more than {MAX_INSTANCES} node instances"),
        ));
    }
    let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
    out.push((node.clone(), world));
    path.push(node.index());
    for child in node.children() {
        walk(child, world, path, out)?;
    }
    path.pop();
    Ok(())
}

/// One primitive's place in the mesh and what colours it.
struct Prim {
    vertices: std::ops::Range<usize>,
    triangles: std::ops::Range<usize>,
    factor: [u8; 4],
    texture: Option<u32>,
    colours: Option<Vec<[u8; 4]>>,
}

/// Appends packed float triples to `out`: moved when `out` is empty and the
/// allocation holds whole triples, else copied.
fn append(out: &mut Vec<[f32; 3]>, v: Vec<f32>) {
    if out.is_empty() {
        match bytemuck::allocation::try_cast_vec(v) {
            Ok(v) => *out = v,
            Err((_, v)) => out.extend_from_slice(bytemuck::cast_slice(&v)),
        }
    } else {
        out.extend_from_slice(bytemuck::cast_slice(&v));
    }
}

/// The bytes of an accessor stored packed (no stride beyond its element,
/// not sparse), when it lies inside its buffer.
fn packed_bytes<'a>(a: &gltf::Accessor<'_>, buffers: &'a [Cow<'_, [u8]>]) -> Option<&'a [u8]> {
    if a.sparse().is_some() || a.normalized() {
        return None;
    }
    let view = a.view()?;
    let size = a.size();
    if view.stride().is_some_and(|s| s != size) {
        return None;
    }
    let start = view.offset().checked_add(a.offset())?;
    let len = a.count().checked_mul(size)?;
    if a.offset().checked_add(len)? > view.length() {
        return None;
    }
    buffers
        .get(view.buffer().index())?
        .get(start..start.checked_add(len)?)
}

/// The accessors a primitive is read through have the types glTF allows
/// them (the gltf crate's reader asserts it, or reaches `unreachable!`):
/// POSITION and NORMAL VEC3 of float, TEXCOORD_0 VEC2 of float, u8 or u16,
/// COLOR_0 VEC3 or VEC4 of those, indices SCALAR of u8, u16 or u32.
fn check_accessors(prim: &gltf::Primitive<'_>, mesh: usize) -> Result<(), ForeignError> {
    use gltf::Semantic;
    use gltf::accessor::{DataType as D, Dimensions as N};
    let allowed = |sem: &Semantic, t: D, n: N| match sem {
        Semantic::Positions | Semantic::Normals => t == D::F32 && n == N::Vec3,
        Semantic::TexCoords(0) => matches!(t, D::F32 | D::U8 | D::U16) && n == N::Vec2,
        Semantic::Colors(0) => {
            matches!(t, D::F32 | D::U8 | D::U16) && matches!(n, N::Vec3 | N::Vec4)
        }
        _ => true,
    };
    let bad = |what: String, a: &gltf::Accessor<'_>| {
        err(
            Place::File,
            format!(
                "mesh {mesh}: its {what} accessor {} holds {:?} of {:?}, which glTF does not allow there",
                a.index(),
                a.dimensions(),
                a.data_type()
            ),
        )
    };
    // No elements (glTF asks for one at least; the reader subtracts one
    // unchecked), or a stride under the element's size (it asserts that).
    let stride = |a: &gltf::Accessor<'_>| match a.view().and_then(|v| v.stride()) {
        _ if a.count() == 0 => Err(err(
            Place::File,
            format!("mesh {mesh}: accessor {} has no elements", a.index()),
        )),
        Some(st) if st < a.size() => Err(err(
            Place::File,
            format!(
                "mesh {mesh}: accessor {} has elements of {} bytes in a buffer view whose stride is {st}",
                a.index(),
                a.size()
            ),
        )),
        _ => Ok(()),
    };
    // Every attribute has as many elements as POSITION (glTF asks it; the
    // lists are laid side by side).
    let count = prim.get(&Semantic::Positions).map(|a| a.count());
    for (sem, a) in prim.attributes() {
        if !allowed(&sem, a.data_type(), a.dimensions()) {
            return Err(bad(format!("{sem:?}"), &a));
        }
        stride(&a)?;
        if let Some(c) = count
            && a.count() != c
        {
            return Err(err(
                Place::File,
                format!(
                    "mesh {mesh}: its {sem:?} accessor {} has {} elements, its POSITION {c}",
                    a.index(),
                    a.count()
                ),
            ));
        }
    }
    if let Some(a) = prim.indices() {
        if !(matches!(a.data_type(), D::U8 | D::U16 | D::U32) && a.dimensions() == N::Scalar) {
            return Err(bad("indices".into(), &a));
        }
        stride(&a)?;
    }
    Ok(())
}

/// A packed float accessor's values, copied in one go (the bytes need
/// not be aligned).
fn packed_f32(a: &gltf::Accessor<'_>, buffers: &[Cow<'_, [u8]>]) -> Option<Vec<f32>> {
    if a.data_type() != gltf::accessor::DataType::F32 {
        return None;
    }
    packed_bytes(a, buffers).map(aligned_copy)
}

/// Plain-old-data values from bytes, copied on all cores into memory
/// that is not zeroed first when the bytes are aligned for `T`, else
/// through a zeroed buffer.
fn aligned_copy<T: bytemuck::Pod + Send + Sync>(b: &[u8]) -> Vec<T> {
    match bytemuck::try_cast_slice::<u8, T>(b) {
        Ok(v) => {
            let mut out = Vec::with_capacity(v.len());
            out.par_extend(v.par_iter().with_min_len(1 << 16).copied());
            out
        }
        Err(_) => bytemuck::pod_collect_to_vec(b),
    }
}

/// A packed index accessor's values as u32 (u8 and u16 widened).
fn packed_u32(a: &gltf::Accessor<'_>, buffers: &[Cow<'_, [u8]>]) -> Option<Vec<u32>> {
    use gltf::accessor::DataType;
    if a.dimensions() != gltf::accessor::Dimensions::Scalar {
        return None;
    }
    let b = packed_bytes(a, buffers)?;
    match a.data_type() {
        DataType::U32 => Some(aligned_copy(b)),
        DataType::U16 => Some(
            b.chunks_exact(2)
                .map(|c| u32::from(u16::from_le_bytes([c[0], c[1]])))
                .collect(),
        ),
        DataType::U8 => Some(b.iter().map(|&v| u32::from(v)).collect()),
        _ => None,
    }
}

/// A glTF image, decoded: from a buffer view, a `data:` URI or a file
/// beside the model; `None` (with a note) when it cannot be.
fn image_of(
    image: &gltf::Image<'_>,
    buffers: &[Cow<'_, [u8]>],
    side: SideFiles<'_>,
    notes: &mut Vec<String>,
) -> Option<std::sync::Arc<meshlight_ply::TextureImage>> {
    let i = image.index();
    let label = image
        .name()
        .map_or_else(|| format!("image {i}"), |n| format!("image {i} ({n})"));
    match image.source() {
        gltf::image::Source::View { view, .. } => {
            let bytes = buffers
                .get(view.buffer().index())
                .and_then(|b| b.get(view.offset()..view.offset().checked_add(view.length())?));
            let Some(bytes) = bytes else {
                notes.push(format!(
                    "{label}: its buffer view lies outside the buffer; drawn without it"
                ));
                return None;
            };
            decoded(&label, bytes, notes)
        }
        gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => {
            let payload = uri
                .split_once(";base64,")
                .map(|(_, p)| base64::engine::general_purpose::STANDARD.decode(p));
            match payload {
                Some(Ok(bytes)) => decoded(&label, &bytes, notes),
                _ => {
                    notes.push(format!(
                        "{label}: a data URI that is not valid base64; drawn without it"
                    ));
                    None
                }
            }
        }
        gltf::image::Source::Uri { uri, .. } => {
            crate::texture::load(&percent_decoded(uri), side, false, notes)
        }
    }
}

/// An image inside the file decoded (glTF's v runs down the image), or a
/// note saying why not.
fn decoded(
    label: &str,
    bytes: &[u8],
    notes: &mut Vec<String>,
) -> Option<std::sync::Arc<meshlight_ply::TextureImage>> {
    match crate::texture::decode(label, bytes, false) {
        Ok(t) => Some(std::sync::Arc::new(t)),
        Err(e) => {
            notes.push(format!(
                "{label} could not be decoded ({e}); drawn without it"
            ));
            None
        }
    }
}

/// Each buffer's bytes: the GLB's binary chunk, a `data:` URI's, or a file
/// beside the model; each at least as long as it declares.
fn buffers<'a>(
    doc: &gltf::Document,
    bin: Option<&'a [u8]>,
    side: SideFiles<'_>,
) -> Result<Vec<Cow<'a, [u8]>>, ForeignError> {
    doc.buffers()
        .map(|b| {
            let i = b.index();
            let data: Cow<'a, [u8]> = match b.source() {
                gltf::buffer::Source::Bin => Cow::Borrowed(bin.ok_or_else(|| {
                    err(
                        Place::File,
                        format!("buffer {i} is the GLB's binary chunk, and there is none"),
                    )
                })?),
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    let payload = uri.split_once(";base64,").map(|(_, p)| p).ok_or_else(|| {
                        err(
                            Place::File,
                            format!("buffer {i}: a data URI that is not base64"),
                        )
                    })?;
                    Cow::Owned(
                        base64::engine::general_purpose::STANDARD
                            .decode(payload)
                            .map_err(|e| {
                                err(
                                    Place::File,
                                    format!("buffer {i}: bad base64 in its data URI: {e}"),
                                )
                            })?,
                    )
                }
                gltf::buffer::Source::Uri(uri) => {
                    let name = percent_decoded(uri);
                    Cow::Owned(side(&name).map_err(|e| {
                        err(
                            Place::File,
                            format!("buffer {i}: {name} cannot be read: {e}"),
                        )
                    })?)
                }
            };
            if data.len() < b.length() {
                return Err(err(
                    Place::File,
                    format!(
                        "buffer {i} declares {} bytes and has {}",
                        b.length(),
                        data.len()
                    ),
                ));
            }
            Ok(data)
        })
        .collect()
}

/// A relative URI's `%XX` escapes decoded.
/// The external files (buffers, images) a glTF or GLB names, decoded as
/// the reader decodes them; none for a document that does not parse.
pub(crate) fn side_names(bytes: &[u8]) -> Vec<String> {
    let Ok((json, _)) = chunks(bytes) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&json) else {
        return Vec::new();
    };
    let mut out: Vec<String> = Vec::new();
    for key in ["buffers", "images"] {
        for item in v.get(key).and_then(|a| a.as_array()).into_iter().flatten() {
            if let Some(uri) = item.get("uri").and_then(|u| u.as_str())
                && !uri.starts_with("data:")
            {
                let name = percent_decoded(uri);
                if !out.contains(&name) {
                    out.push(name);
                }
            }
        }
    }
    out
}

fn percent_decoded(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut k = 0;
    while k < b.len() {
        if b[k] == b'%'
            && k + 2 < b.len()
            && let Ok(v) =
                u8::from_str_radix(std::str::from_utf8(&b[k + 1..k + 3]).unwrap_or("x"), 16)
        {
            out.push(v);
            k += 3;
        } else {
            out.push(b[k]);
            k += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}
