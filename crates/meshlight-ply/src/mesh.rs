//! The mesh view: the usual property names mapped onto flat mesh buffers.
//!
//! | mesh buffer | PLY element | properties |
//! |---|---|---|
//! | positions | `vertex` (or `point`) | `x y z` (`z` optional), any numeric type |
//! | normals | `vertex` | `nx ny nz` |
//! | colours | `vertex` | `red green blue [alpha]` or `diffuse_red ...`, uchar or float |
//! | uvs | `vertex` | `u v`, `s t`, `texture_u texture_v`, `texture_s texture_t` |
//! | faces | `face` | `vertex_indices` or `vertex_index`, any integer types |
//! | strips | `tristrips` | `vertex_indices`, `-1` restarts a strip |
//! | face colours | `face` | as for vertices |
//!
//! Polygons stay polygons: [`Faces::Polygons`] holds CSR offsets and indices.
//! When every face is a triangle they are stored as [`Faces::Triangles`] directly.

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::data::{Column, ElementData, ListColumn, ListLengths, PlyData, PropertyData, Scalar};
use crate::error::{Error, ErrorKind, Location, Warning};
use crate::header::ElementDef;
use crate::header::Header;
use crate::read::{Positions, ReadOptions, read_impl};

/// Element names read as the vertex list, in order of preference.
pub(crate) const VERTEX_ELEMENTS: [&str; 4] = ["vertex", "point", "vertices", "points"];

/// Texture-coordinate property pairs, in the order the mesh view tries them.
const UV_GROUPS: [[&str; 2]; 4] = [
    ["u", "v"],
    ["s", "t"],
    ["texture_u", "texture_v"],
    ["texture_s", "texture_t"],
];
use crate::with_column;

/// The faces of a mesh.
#[derive(Debug, Clone, PartialEq)]
pub enum Faces {
    /// Every face is a triangle: `indices` holds three vertex indices per face,
    /// ready for an index buffer (see [`Faces::triangles`] for `[u32; 3]` access).
    Triangles {
        /// Vertex indices, three per triangle.
        indices: Vec<u32>,
    },
    /// General polygons in CSR form: face `i` is `indices[offsets[i]..offsets[i+1]]`.
    Polygons {
        /// `faces + 1` monotone offsets into `indices`, starting at 0.
        offsets: Vec<u32>,
        /// Vertex indices, face after face.
        indices: Vec<u32>,
    },
}

impl Default for Faces {
    /// No faces (an empty triangle list).
    fn default() -> Faces {
        Faces::Triangles {
            indices: Vec::new(),
        }
    }
}

impl Faces {
    /// Number of faces.
    #[must_use]
    pub fn len(&self) -> usize {
        match self {
            Faces::Triangles { indices } => indices.len() / 3,
            Faces::Polygons { offsets, .. } => offsets.len().saturating_sub(1),
        }
    }

    /// Whether there are no faces.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The vertex indices of face `i`.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[must_use]
    pub fn face(&self, i: usize) -> &[u32] {
        match self {
            Faces::Triangles { indices } => &indices[3 * i..3 * i + 3],
            Faces::Polygons { offsets, indices } => {
                &indices[offsets[i] as usize..offsets[i + 1] as usize]
            }
        }
    }

    /// The triangles, when every face is one (`None` for [`Faces::Polygons`]).
    #[must_use]
    pub fn triangles(&self) -> Option<&[[u32; 3]]> {
        match self {
            Faces::Triangles { indices } => Some(bytemuck::cast_slice(indices)),
            Faces::Polygons { .. } => None,
        }
    }

    /// How many faces have each number of vertices.
    #[must_use]
    pub fn size_histogram(&self) -> BTreeMap<usize, u64> {
        let mut h = BTreeMap::new();
        match self {
            Faces::Triangles { indices } => {
                if !indices.is_empty() {
                    h.insert(3, (indices.len() / 3) as u64);
                }
            }
            Faces::Polygons { offsets, .. } => {
                for w in offsets.windows(2) {
                    *h.entry((w[1] - w[0]) as usize).or_insert(0) += 1;
                }
            }
        }
        h
    }

    /// Triangles after splitting every polygon of n >= 3 vertices into n - 2.
    #[must_use]
    pub fn fan_triangle_count(&self) -> u64 {
        self.size_histogram()
            .iter()
            .map(|(&n, &c)| n.saturating_sub(2) as u64 * c)
            .sum()
    }
}

/// A mesh read from a PLY file (`Default`: no vertex and no face).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlyMesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals, when the file has `nx ny nz`.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex RGBA colours, when the file has them (alpha 255 when absent).
    pub colors: Option<Vec<[u8; 4]>>,
    /// Per-vertex texture coordinates.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Faces from the `face` element.
    pub faces: Faces,
    /// Triangles from the `tristrips` element (empty when there is none).
    pub strip_triangles: Vec<[u32; 3]>,
    /// Per-face RGBA colours.
    pub face_colors: Option<Vec<[u8; 4]>>,
    /// The images the uvs index (a PLY's `comment TextureFile`, an OBJ's
    /// `map_Kd`, a glTF's base colour texture), decoded by the reader that
    /// found them; this crate reads none.
    pub textures: Textures,
}

/// A decoded texture image: 8-bit RGBA rows, top row first, sRGB-encoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextureImage {
    /// The file (or the glTF image) it came from, for messages.
    pub name: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width * height` RGBA texels, row by row from the top.
    pub rgba: Vec<u8>,
    /// Whether `v = 0` is the image's bottom row (OBJ, PLY, OFF: OpenGL's
    /// convention) rather than its top row (glTF).
    pub v_up: bool,
}

/// The images a mesh is textured with, and which face uses which
/// (`Default`: none).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Textures {
    /// The images, shared (a viewer keeps the mesh twice while it works).
    pub images: Vec<std::sync::Arc<TextureImage>>,
    /// Per face, its image's index in `images`, or [`Textures::NONE`] for an
    /// untextured face; `None`: every face uses `images[0]`.
    pub per_face: Option<Vec<u32>>,
    /// Texture coordinates per face corner (a PLY face's `texcoord` list,
    /// as MeshLab writes them), in the order of the faces' indices, when the
    /// vertices have none: the mesh is split into a vertex per distinct
    /// (vertex, uv) when it is built.
    pub corner_uvs: Option<Vec<[f32; 2]>>,
}

impl Textures {
    /// A face without a texture.
    pub const NONE: u32 = u32::MAX;

    /// Whether there is no image.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// The image face `f` uses, if any.
    #[must_use]
    pub fn of_face(&self, f: usize) -> Option<u32> {
        if self.images.is_empty() {
            return None;
        }
        match &self.per_face {
            None => Some(0),
            Some(p) => p
                .get(f)
                .copied()
                .filter(|&i| (i as usize) < self.images.len()),
        }
    }
}

impl PlyMesh {
    /// Axis-aligned bounds of the finite positions, `None` when there are none.
    #[must_use]
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let fold = |acc: Option<([f32; 3], [f32; 3])>, p: &[f32; 3]| {
            if !p.iter().all(|v| v.is_finite()) {
                return acc;
            }
            Some(match acc {
                None => (*p, *p),
                Some((lo, hi)) => (
                    [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                    [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
                ),
            })
        };
        let merge = |a: Option<([f32; 3], [f32; 3])>, b: Option<([f32; 3], [f32; 3])>| match (a, b)
        {
            (None, x) | (x, None) => x,
            (Some((al, ah)), Some((bl, bh))) => Some((
                [al[0].min(bl[0]), al[1].min(bl[1]), al[2].min(bl[2])],
                [ah[0].max(bh[0]), ah[1].max(bh[1]), ah[2].max(bh[2])],
            )),
        };
        self.positions
            .par_chunks(1 << 16)
            .map(|c| c.iter().fold(None, fold))
            .reduce(|| None, merge)
    }

    /// Whether the vertices have normals and every one is (0, 0, 0): no
    /// normals at all, as 3D Gaussian Splatting files and some exporters
    /// write them. (An empty vertex list has none to be zero.)
    #[must_use]
    pub fn zero_normals(&self) -> bool {
        self.normals
            .as_ref()
            .is_some_and(|n| !n.is_empty() && n.par_iter().all(|v| v.iter().all(|&c| c == 0.0)))
    }

    /// Number of triangles after fan-splitting faces, plus strip triangles.
    #[must_use]
    pub fn triangle_count(&self) -> u64 {
        self.faces.fan_triangle_count() + self.strip_triangles.len() as u64
    }
}

/// The vertex element the mesh view takes positions from (`vertex`, or
/// `point`, `vertices`, `points`), and which of x, y and z it lacks (the
/// mesh view reads a missing one as 0). `None` without such an element.
#[must_use]
pub fn missing_axes(header: &Header) -> Option<(&str, Vec<&'static str>)> {
    let e = VERTEX_ELEMENTS
        .iter()
        .find_map(|n| header.element_index(n))
        .map(|i| &header.elements[i])?;
    let missing = ["x", "y", "z"]
        .into_iter()
        .filter(|a| e.property_index(a).is_none())
        .collect();
    Some((e.name.as_str(), missing))
}

/// Reads the header and the mesh view of a PLY file held in memory.
///
/// # Errors
/// As [`read`](crate::read()), plus mesh errors such as a face index out of range.
pub fn read_mesh(
    bytes: &[u8],
    options: &ReadOptions<'_>,
) -> Result<(Header, PlyMesh, Vec<Warning>), Error> {
    let (mut data, positions) = read_impl(bytes, options, &VERTEX_ELEMENTS)?;
    let warnings = std::mem::take(&mut data.warnings);
    let header = data.header.clone();
    let mesh = PlyMesh::build(data, positions).map_err(|e| crate::locate::place(bytes, e))?;
    Ok((header, mesh, warnings))
}

/// What the mesh view does not take from a file (see [`read_mesh_with_rest`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshRest {
    /// The vertex element's other properties (one row per vertex), if any.
    pub vertex: Option<ElementData>,
    /// The face element's other properties (one row per face row), if any.
    pub face: Option<ElementData>,
    /// Every other element, whole, in file order.
    pub others: Vec<ElementData>,
}

/// [`read_mesh`], also returning the rest of the file: every element and
/// property the mesh view does not take. The vertex element keeps what is not
/// x y z, normals, its colour group or its texture-coordinate group; the face
/// element what is not its index list or colour group; strips are taken whole
/// (they become faces); other elements stay whole. A writer of the mesh can
/// put them back.
///
/// # Errors
/// As [`read_mesh`].
pub fn read_mesh_with_rest(
    bytes: &[u8],
    options: &ReadOptions<'_>,
) -> Result<(Header, PlyMesh, MeshRest, Vec<Warning>), Error> {
    let (mut data, positions) = read_impl(bytes, options, &VERTEX_ELEMENTS)?;
    let warnings = std::mem::take(&mut data.warnings);
    let header = data.header.clone();
    let rest = split_rest(&mut data);
    let mesh = PlyMesh::build(data, positions).map_err(|e| crate::locate::place(bytes, e))?;
    Ok((header, mesh, rest, warnings))
}

/// What the mesh view takes of an element.
enum Taken {
    /// These properties of the vertex element (the same choices as
    /// [`PlyMesh::from_data`]).
    Vertex(Vec<&'static str>),
    /// These properties of the face element.
    Face(Vec<&'static str>),
    /// All of it (strips).
    All,
    /// Nothing (any other element).
    Nothing,
}

fn taken_names(header: &Header, e: &ElementDef) -> Taken {
    let first = |names: &[&'static str]| {
        names
            .iter()
            .copied()
            .find(|n| header.element_index(n).is_some())
    };
    let has = |n: &str| e.property_index(n).is_some();
    let colours = || -> Vec<&'static str> {
        const GROUPS: [[&str; 4]; 2] = [
            ["red", "green", "blue", "alpha"],
            [
                "diffuse_red",
                "diffuse_green",
                "diffuse_blue",
                "diffuse_alpha",
            ],
        ];
        GROUPS
            .iter()
            .find(|g| g[..3].iter().all(|n| has(n)))
            .map_or(Vec::new(), |g| g.to_vec())
    };
    if Some(e.name.as_str()) == first(&VERTEX_ELEMENTS) {
        let mut t = vec!["x", "y", "z"];
        if ["nx", "ny", "nz"].iter().all(|n| has(n)) {
            t.extend(["nx", "ny", "nz"]);
        }
        t.extend(colours());
        if let Some(g) = UV_GROUPS.iter().find(|g| g.iter().all(|n| has(n))) {
            t.extend(g);
        }
        Taken::Vertex(t)
    } else if Some(e.name.as_str()) == first(&["face", "faces"]) {
        let mut t: Vec<&'static str> = ["vertex_indices", "vertex_index"]
            .into_iter()
            .find(|n| has(n))
            .into_iter()
            .collect();
        t.extend(colours());
        Taken::Face(t)
    } else if e.name == "tristrips" {
        Taken::All
    } else {
        Taken::Nothing
    }
}

/// Moves the properties and elements the mesh view does not take out of
/// `data` (see [`read_mesh_with_rest`]). An element whose every property is
/// left keeps copies in `data`, so that its row count is still known there.
fn split_rest(data: &mut PlyData) -> MeshRest {
    let mut rest = MeshRest::default();
    let header = data.header.clone();
    let mut keep = Vec::with_capacity(data.elements.len());
    for mut e in std::mem::take(&mut data.elements) {
        let (taken, slot) = match taken_names(&header, &e.def) {
            Taken::All => {
                keep.push(e);
                continue;
            }
            Taken::Nothing => {
                rest.others.push(e);
                continue;
            }
            Taken::Vertex(t) => (t, &mut rest.vertex),
            Taken::Face(t) => (t, &mut rest.face),
        };
        let left: Vec<usize> = (0..e.def.properties.len())
            .filter(|&i| !taken.contains(&e.def.properties[i].name.as_str()))
            .collect();
        let mut part = ElementData {
            def: ElementDef {
                name: e.def.name.clone(),
                count: e.def.count,
                properties: left.iter().map(|&i| e.def.properties[i].clone()).collect(),
            },
            properties: Vec::with_capacity(left.len()),
        };
        if left.len() == e.def.properties.len() {
            part.properties = e.properties.clone();
        } else {
            // Highest first, so the indices still to come stay valid.
            let mut moved: Vec<PropertyData> = left
                .iter()
                .rev()
                .map(|&i| {
                    e.def.properties.remove(i);
                    e.properties.remove(i)
                })
                .collect();
            moved.reverse();
            part.properties = moved;
        }
        if !part.def.properties.is_empty() {
            *slot = Some(part);
        }
        keep.push(e);
    }
    data.elements = keep;
    data.header.elements = data.elements.iter().map(|e| e.def.clone()).collect();
    rest
}

/// Rows of data an element holds: the length of its columns. An element with no
/// properties holds none, whatever its header count says (that count is not
/// bounded by the file's size, so it must never size an allocation).
fn data_rows(e: &ElementData) -> usize {
    e.properties.first().map_or(0, PropertyData::rows)
}

fn mesh_err(e: &ElementData, prop: &str, kind: ErrorKind) -> Error {
    Error::new(
        kind,
        Location {
            element: Some(e.def.name.clone()),
            property: Some(prop.to_owned()),
            ..Location::default()
        },
    )
}

fn take_scalar(e: &mut ElementData, name: &str) -> Result<Option<Column>, Error> {
    let Some(i) = e.def.property_index(name) else {
        return Ok(None);
    };
    match &mut e.properties[i] {
        PropertyData::Scalar(c) => Ok(Some(std::mem::replace(c, Column::U8(Vec::new())))),
        PropertyData::List(_) => Err(mesh_err(
            e,
            name,
            ErrorKind::BadMeshProperty(format!("property '{name}' is a list, expected a scalar")),
        )),
    }
}

fn into_f32(c: Column) -> Vec<f32> {
    match c {
        Column::F32(v) => v,
        other => other.to_f32_vec(),
    }
}

/// Interleaves equal-length columns into fixed-size arrays.
fn interleave<const N: usize>(cols: [Vec<f32>; N]) -> Vec<[f32; N]> {
    let n = cols[0].len();
    let mut out = vec![[0f32; N]; n];
    out.par_chunks_mut(1 << 16)
        .enumerate()
        .for_each(|(k, dst)| {
            let base = k << 16;
            for (i, d) in dst.iter_mut().enumerate() {
                for (c, col) in cols.iter().enumerate() {
                    d[c] = col[base + i];
                }
            }
        });
    out
}

fn vec_group<const N: usize>(
    e: &mut ElementData,
    names: [&str; N],
) -> Result<Option<Vec<[f32; N]>>, Error> {
    if names.iter().any(|n| e.def.property_index(n).is_none()) {
        return Ok(None);
    }
    let mut cols: [Vec<f32>; N] = std::array::from_fn(|_| Vec::new());
    for (c, name) in cols.iter_mut().zip(names) {
        *c = into_f32(take_scalar(e, name)?.unwrap_or(Column::F32(Vec::new())));
    }
    Ok(Some(interleave(cols)))
}

fn color_channel(c: Column) -> Vec<u8> {
    match c {
        Column::U8(v) => v,
        Column::F32(v) => v.iter().map(|&x| unit_to_u8(f64::from(x))).collect(),
        Column::F64(v) => v.iter().map(|&x| unit_to_u8(x)).collect(),
        other => {
            with_column!(other, v => v.iter().map(|&x| x.to_f64().clamp(0.0, 255.0) as u8).collect())
        }
    }
}

fn unit_to_u8(x: f64) -> u8 {
    if x.is_nan() {
        0
    } else {
        (x.clamp(0.0, 1.0) * 255.0).round() as u8
    }
}

fn colors(e: &mut ElementData) -> Result<Option<Vec<[u8; 4]>>, Error> {
    for prefix in ["", "diffuse_"] {
        let names = ["red", "green", "blue", "alpha"].map(|c| format!("{prefix}{c}"));
        if names[..3].iter().all(|n| e.def.property_index(n).is_some()) {
            let mut ch: Vec<Vec<u8>> = Vec::with_capacity(4);
            for n in &names[..3] {
                ch.push(color_channel(
                    take_scalar(e, n)?.unwrap_or(Column::U8(Vec::new())),
                ));
            }
            let alpha = take_scalar(e, &names[3])?.map(color_channel);
            let out = (0..ch[0].len())
                .map(|i| {
                    [
                        ch[0][i],
                        ch[1][i],
                        ch[2][i],
                        alpha.as_ref().map_or(255, |a| a[i]),
                    ]
                })
                .collect();
            return Ok(Some(out));
        }
    }
    Ok(None)
}

/// Converts a list of vertex indices into `u32`, checking every index against `vertices`.
fn index_values(
    e: &ElementData,
    list: ListColumn,
    name: &str,
    vertices: usize,
) -> Result<(ListLengths, Vec<u32>), Error> {
    let ListColumn {
        lengths, values, ..
    } = list;
    let row_of = |k: usize| -> u64 {
        match &lengths {
            ListLengths::Fixed(n) => (k / (*n).max(1)) as u64,
            ListLengths::Offsets(o) => (o.partition_point(|&x| x <= k as u64) - 1) as u64,
        }
    };
    let bad = |k: usize, index: i64| {
        let mut err = mesh_err(
            e,
            name,
            ErrorKind::IndexOutOfRange {
                index,
                vertices: vertices as u64,
            },
        );
        err.location.row = Some(row_of(k));
        err
    };
    fn check<T: Scalar>(v: &[T], vertices: usize) -> Option<usize> {
        let limit = vertices as i64;
        let ok = |x: &T| x.to_i64().is_some_and(|i| i >= 0 && i < limit);
        // A branch-free pass first (it vectorises); the position only on failure.
        if v.iter().fold(true, |acc, x| acc & ok(x)) {
            None
        } else {
            v.iter().position(|x| !ok(x))
        }
    }
    /// For 32-bit indices: negative `i32`s become huge as `u32`, so one max does the check.
    fn check_u32(v: &[u32], vertices: usize) -> Option<usize> {
        let max = v.iter().copied().fold(0u32, u32::max);
        if (max as usize) < vertices {
            None
        } else {
            v.iter().position(|&x| x as usize >= vertices)
        }
    }
    fn first_bad<T: Scalar>(v: &[T], vertices: usize) -> Option<usize> {
        let check = |c: &[T]| {
            if T::TYPE == crate::ScalarType::I32 || T::TYPE == crate::ScalarType::U32 {
                check_u32(bytemuck::cast_slice(c), vertices)
            } else {
                check(c, vertices)
            }
        };
        v.par_chunks(1 << 16)
            .enumerate()
            .find_first(|(_, c)| check(c).is_some())
            .map(|(k, c)| (k << 16) + check(c).unwrap_or(0))
    }
    let out = match values {
        Column::U32(v) => {
            if let Some(k) = first_bad(&v, vertices) {
                return Err(bad(k, i64::from(v[k])));
            }
            v
        }
        Column::I32(v) => {
            if let Some(k) = first_bad(&v, vertices) {
                return Err(bad(k, i64::from(v[k])));
            }
            bytemuck::allocation::cast_vec(v)
        }
        Column::F32(_) | Column::F64(_) => {
            return Err(mesh_err(
                e,
                name,
                ErrorKind::BadMeshProperty(format!(
                    "property '{name}' has float items, expected integers"
                )),
            ));
        }
        other => with_column!(other, v => {
            if let Some(k) = first_bad(&v, vertices) {
                return Err(bad(k, v[k].to_i64().unwrap_or(-1)));
            }
            v.iter().map(|&x| x.to_i64().unwrap_or(0) as u32).collect()
        }),
    };
    Ok((lengths, out))
}

fn take_list(e: &mut ElementData, names: &[&str]) -> Result<Option<(String, ListColumn)>, Error> {
    for &name in names {
        if let Some(i) = e.def.property_index(name) {
            let empty = ListColumn {
                lengths: ListLengths::Fixed(0),
                values: Column::U8(Vec::new()),
                rows: 0,
            };
            return match std::mem::replace(&mut e.properties[i], PropertyData::List(empty)) {
                PropertyData::List(l) => Ok(Some((name.to_owned(), l))),
                PropertyData::Scalar(_) => Err(mesh_err(
                    e,
                    name,
                    ErrorKind::BadMeshProperty(format!(
                        "property '{name}' is a scalar, expected a list"
                    )),
                )),
            };
        }
    }
    Ok(None)
}

fn faces_of(e: &mut ElementData, vertices: usize) -> Result<Faces, Error> {
    // Before any column is taken out of the element.
    let rows = data_rows(e);
    let Some((name, list)) = take_list(e, &["vertex_indices", "vertex_index"])? else {
        return Ok(Faces::Polygons {
            offsets: vec![0; rows + 1],
            indices: Vec::new(),
        });
    };
    let (lengths, indices) = index_values(e, list, &name, vertices)?;
    Ok(match lengths {
        ListLengths::Fixed(3) => Faces::Triangles { indices },
        other => {
            let too_many = || {
                let kind = ErrorKind::BadMeshProperty("more than 2^32 face indices".into());
                mesh_err(e, &name, kind)
            };
            u32::try_from(indices.len()).map_err(|_| too_many())?;
            let offsets: Vec<u32> = match other {
                // `indices.len()` fits in u32, so every offset does.
                ListLengths::Fixed(n) => (0..=rows as u64).map(|i| (i * n as u64) as u32).collect(),
                ListLengths::Offsets(o) => o.into_iter().map(|x| x as u32).collect(),
            };
            Faces::Polygons { offsets, indices }
        }
    })
}

/// Triangles of strips with `-1` restarts; alternate triangles flip to keep the winding.
/// Triangles with a repeated index (the stitching between strips) are dropped.
fn strip_triangles(e: &ElementData, vertices: usize) -> Result<Vec<[u32; 3]>, Error> {
    let Some((name, PropertyData::List(list))) = ["vertex_indices", "vertex_index"]
        .iter()
        .find_map(|n| e.property(n).map(|p| (*n, p)))
    else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for row in 0..list.rows {
        let mut strip: Vec<u32> = Vec::new();
        let mut flush = |strip: &mut Vec<u32>| {
            for (k, w) in strip.windows(3).enumerate() {
                let t = if k % 2 == 0 {
                    [w[0], w[1], w[2]]
                } else {
                    [w[1], w[0], w[2]]
                };
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                    out.push(t);
                }
            }
            strip.clear();
        };
        for k in list.row_range(row) {
            let v = list.values.get_f64(k) as i64;
            if v == -1 {
                flush(&mut strip);
            } else if v < 0 || v >= vertices as i64 {
                let mut err = mesh_err(
                    e,
                    name,
                    ErrorKind::IndexOutOfRange {
                        index: v,
                        vertices: vertices as u64,
                    },
                );
                err.location.row = Some(row as u64);
                return Err(err);
            } else {
                strip.push(v as u32);
            }
        }
        flush(&mut strip);
    }
    Ok(out)
}

impl PlyMesh {
    /// Builds the mesh view, moving columns out of `data` where it can.
    ///
    /// # Errors
    /// A mesh property of the wrong shape, or a face index out of range.
    pub fn from_data(data: PlyData) -> Result<PlyMesh, Error> {
        PlyMesh::build(data, None)
    }

    pub(crate) fn build(mut data: PlyData, positions: Positions) -> Result<PlyMesh, Error> {
        let vi = VERTEX_ELEMENTS
            .iter()
            .find_map(|n| data.header.element_index(n));
        let mut mesh = PlyMesh::default();
        if let Some(vi) = vi {
            let v = &mut data.elements[vi];
            // Every vertex row is a vertex; a missing y or z reads as 0.
            let rows = data_rows(v);
            let decoded = positions.and_then(|(e, p)| (e == vi).then_some(p));
            mesh.positions = match decoded {
                Some(p) => p,
                None => {
                    let mut axes: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::new());
                    for (axis, name) in axes.iter_mut().zip(["x", "y", "z"]) {
                        *axis = match take_scalar(v, name)? {
                            Some(c) => into_f32(c),
                            None => vec![0.0; rows],
                        };
                    }
                    interleave(axes)
                }
            };
            mesh.normals = vec_group(v, ["nx", "ny", "nz"])?;
            mesh.colors = colors(v)?;
            for [a, b] in UV_GROUPS {
                if let Some(uv) = vec_group(v, [a, b])? {
                    mesh.uvs = Some(uv);
                    break;
                }
            }
        }
        let n = mesh.positions.len();
        if let Some(fi) = ["face", "faces"]
            .iter()
            .find_map(|f| data.header.element_index(f))
        {
            let f = &mut data.elements[fi];
            mesh.faces = faces_of(f, n)?;
            mesh.face_colors = colors(f)?;
        }
        if let Some(si) = data.header.element_index("tristrips") {
            mesh.strip_triangles = strip_triangles(&data.elements[si], n)?;
        }
        Ok(mesh)
    }
}
