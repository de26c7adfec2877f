//! The mesh side of `convert` and `info`: tessellation, normals, and writing
//! a mesh back as PLY.

use std::time::Instant;

use glam::Vec3;
use meshlight_mesh::{
    EstimateOptions, NormalWeighting, PolyMesh, TessellationReport, VertexAttributes,
    crease_normals, estimate_normals, tessellate, vertex_normals,
};
use meshlight_ply::{
    Column, ElementData, ElementDef, Header, ListColumn, ListLengths, MeshRest, PlyData, PlyMesh,
    PropertyData, PropertyDef, ScalarType,
};
use rayon::prelude::*;

use crate::{PipelineError, Timings};

/// Which normals `convert` writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalsChoice {
    /// The file's own normals; computed smooth ones when it has none.
    Keep,
    /// Vertex normals averaged over the faces (split at the crease when given).
    Smooth,
    /// One normal per face (its polygon's Newell normal): vertices are split per face.
    Flat,
    /// No normals.
    None,
    /// Estimated from each vertex's neighbours (PCA, consistently
    /// oriented): for point clouds, and scans with broken faces.
    Estimate(EstimateOptions),
}

/// What the mesh pipeline of `convert` should do.
#[derive(Clone, Copy, Debug)]
pub struct MeshArgs {
    /// Write triangles: polygons are tessellated, degenerate faces dropped.
    pub triangulate: bool,
    /// Which normals to write.
    pub normals: NormalsChoice,
    /// How face normals are weighted into computed vertex normals.
    pub weighting: NormalWeighting,
    /// Split computed normals where faces meet at more than this many degrees.
    pub crease: Option<f32>,
    /// Orient the faces first ([`PolyMesh::orient`]): a consistent winding
    /// in every piece, each piece facing outwards.
    pub orient: bool,
}

/// What the mesh pipeline did, for the user.
pub struct MeshReport {
    /// What tessellation did, when it ran.
    pub tessellation: Option<TessellationReport>,
    /// Which normals were written, in words.
    pub normals: &'static str,
    /// Vertices that no face with area touches (they got the fallback normal).
    pub fallbacks: usize,
    /// Vertices added by splitting along creases.
    pub split_vertices: usize,
    /// Vertices with a non-finite position left out, and the faces that used them.
    pub non_finite: (usize, usize),
    /// What the input has that the written mesh cannot carry (a property
    /// whose name the mesh's own would repeat, face data of another length
    /// than the faces), for a note.
    pub not_written: Vec<String>,
    /// What orienting did, when it was asked for.
    pub orientation: Option<meshlight_mesh::Orientation>,
}

/// Runs the mesh pipeline and builds the PLY data to write.
///
/// # Errors
/// When the PLY data does not make a mesh, or has more vertices than an
/// `int` index can name.
///
/// `rest` is what the mesh view did not take (`read_mesh_with_rest`): its
/// vertex properties follow the vertices (a vertex split at a crease copies
/// its source's values), its face properties the faces (each triangle takes
/// its polygon's), and its other elements are written as they were.
pub fn convert(
    ply: PlyMesh,
    header: &Header,
    rest: MeshRest,
    args: MeshArgs,
    timings: &mut Timings,
) -> Result<(PlyData, MeshReport), PipelineError> {
    let (mut mesh, skipped) =
        PolyMesh::from_ply_skipping_non_finite(ply).map_err(PipelineError::Mesh)?;
    let had_normals = mesh.attributes.normals.is_some();
    let mut report = MeshReport {
        tessellation: None,
        normals: "none",
        fallbacks: 0,
        split_vertices: 0,
        not_written: Vec::new(),
        non_finite: (skipped.vertices, skipped.faces),
        orientation: None,
    };
    // The file's rows, before non-finite vertices and their faces were left out.
    let mut rest = Rest::of(
        rest,
        mesh.positions().len() + skipped.vertices,
        mesh.face_count() + skipped.faces,
        &mut report.not_written,
    );
    if let Some(kept) = &skipped.kept {
        rest.keep(kept, skipped.kept_faces.as_deref().unwrap_or(&[]));
    }
    if args.orient && mesh.face_count() > 0 {
        let t = Instant::now();
        report.orientation = Some(mesh.orient().report);
        timings.add("orient_ms", t);
    }
    // Normals are computed on the polygons (each polygon counts once at each
    // corner), then the mesh is tessellated; tessellation adds no vertices.
    let t = Instant::now();
    let vertices_before = mesh.positions().len();
    let crease = match args.normals {
        NormalsChoice::Keep if had_normals => {
            report.normals = "kept from the file";
            None
        }
        NormalsChoice::None => {
            mesh.attributes.normals = None;
            None
        }
        NormalsChoice::Flat => Some(0.0),
        NormalsChoice::Estimate(opts) => {
            let est = estimate_normals(mesh.positions(), &opts);
            timings.add_ms("normals_knn_ms", est.knn_ms);
            timings.add_ms("normals_pca_ms", est.pca_ms);
            timings.add_ms("normals_orient_ms", est.orient_ms);
            report.normals = "estimated from the neighbours";
            report.fallbacks = est.fallbacks;
            mesh.attributes.normals = Some(est.normals);
            None
        }
        NormalsChoice::Keep | NormalsChoice::Smooth => match args.crease {
            Some(c) if c < 180.0 => Some(c),
            _ => {
                let n = vertex_normals(mesh.positions(), mesh.faces(), args.weighting);
                report.normals = "smooth";
                report.fallbacks = n.fallbacks;
                mesh.attributes.normals = Some(n.normals);
                None
            }
        },
    };
    if let Some(angle) = crease {
        let creased = crease_normals(mesh.positions(), mesh.faces(), args.weighting, angle);
        report.normals = if args.normals == NormalsChoice::Flat {
            "flat"
        } else {
            "smooth with crease"
        };
        report.fallbacks = creased.fallbacks;
        rest.split(mesh.positions().len(), &creased.new_vertex_sources);
        mesh = mesh.split(creased);
    }
    report.split_vertices = mesh.positions().len() - vertices_before;
    if args.normals != NormalsChoice::None || had_normals {
        timings.add("normals_ms", t);
    }
    let face_colors = mesh.face_colors.take();
    let (positions, offsets, indices, attributes, face_colors) = if args.triangulate {
        let t = Instant::now();
        let (tri, r) = tessellate(mesh);
        timings.add("tessellate_ms", t);
        report.tessellation = Some(r);
        rest.tessellated(&tri);
        // Each triangle takes its polygon's colour.
        let face_colors = face_colors.map(|c| {
            (0..tri.triangle_count())
                .into_par_iter()
                .map(|t| c[tri.source_of(t)])
                .collect()
        });
        (
            tri.positions,
            None,
            tri.indices,
            tri.attributes,
            face_colors,
        )
    } else {
        let (p, o, i, a) = mesh.into_parts();
        (p, o, i, a, face_colors)
    };
    let mesh = MeshBuffers {
        positions,
        offsets,
        indices,
        attributes,
        face_colors,
    };
    Ok((to_ply(header, mesh, rest, &mut report.not_written)?, report))
}

fn scalar(name: &str, ty: ScalarType) -> PropertyDef {
    PropertyDef::scalar(name, ty)
}

/// The input's data beyond the mesh, following the mesh through the pipeline.
struct Rest {
    /// Extra vertex properties, one row per vertex.
    vertex: Vec<(PropertyDef, PropertyData)>,
    /// Extra face properties, one row per face.
    face: Vec<(PropertyDef, PropertyData)>,
    /// Other elements, whole.
    others: Vec<ElementData>,
}

impl Rest {
    /// Takes `rest` apart; face data that does not match the mesh's faces
    /// (strips added faces, say) cannot follow them and goes to `dropped`.
    fn of(rest: MeshRest, vertices: usize, faces: usize, dropped: &mut Vec<String>) -> Rest {
        let columns = |e: Option<ElementData>, rows: usize, dropped: &mut Vec<String>| {
            let Some(e) = e else { return Vec::new() };
            let name = e.def.name;
            e.def
                .properties
                .into_iter()
                .zip(e.properties)
                .filter(|(def, data)| {
                    let fits = data.rows() == rows;
                    if !fits {
                        dropped.push(format!(
                            "{name}.{} ({} rows for {rows})",
                            def.name,
                            data.rows()
                        ));
                    }
                    fits
                })
                .collect()
        };
        Rest {
            vertex: columns(rest.vertex, vertices, dropped),
            face: columns(rest.face, faces, dropped),
            others: rest.others,
        }
    }

    /// After non-finite vertices and their faces were left out: the rows of
    /// those kept.
    fn keep(&mut self, vertices: &[u32], faces: &[u32]) {
        for (_, data) in &mut self.vertex {
            *data = data.gather(vertices.iter().map(|&v| v as usize));
        }
        for (_, data) in &mut self.face {
            *data = data.gather(faces.iter().map(|&f| f as usize));
        }
    }

    /// After a crease split: the new vertices copy their sources' rows.
    fn split(&mut self, vertices: usize, sources: &[u32]) {
        let rows = (0..vertices).chain(sources.iter().map(|&s| s as usize));
        for (_, data) in &mut self.vertex {
            *data = data.gather(rows.clone());
        }
    }

    /// After tessellation: each triangle takes its polygon's rows.
    fn tessellated(&mut self, tri: &meshlight_mesh::TriMesh) {
        let rows = (0..tri.triangle_count()).map(|t| tri.source_of(t));
        for (_, data) in &mut self.face {
            *data = data.gather(rows.clone());
        }
    }
}

/// Appends `extra` to an element, except a property whose name it already has
/// (named in `dropped`).
fn append(e: &mut ElementData, extra: Vec<(PropertyDef, PropertyData)>, dropped: &mut Vec<String>) {
    for (def, data) in extra {
        if e.def.property_index(&def.name).is_some() {
            dropped.push(format!(
                "{}.{} (the mesh writes its own)",
                e.def.name, def.name
            ));
            continue;
        }
        e.def.properties.push(def);
        e.properties.push(data);
    }
}

/// What [`to_ply`] writes.
struct MeshBuffers {
    positions: Vec<Vec3>,
    offsets: Option<Vec<u32>>,
    indices: Vec<u32>,
    attributes: VertexAttributes,
    face_colors: Option<Vec<[u8; 4]>>,
}

/// A mesh as PLY elements: `vertex` (x y z, then nx ny nz, red green blue alpha, u v
/// when present) and `face` (`vertex_indices`, then red green blue, and alpha
/// unless every face is opaque, when the faces have colours).
fn to_ply(
    header: &Header,
    mesh: MeshBuffers,
    rest: Rest,
    dropped: &mut Vec<String>,
) -> Result<PlyData, PipelineError> {
    let MeshBuffers {
        positions,
        offsets,
        indices,
        attributes,
        face_colors,
    } = mesh;
    let n = positions.len();
    if i32::try_from(n).is_err() {
        return Err(PipelineError::TooManyVertices);
    }
    let mut props = Vec::new();
    let mut cols = Vec::new();
    let axis3 = |names: [&str; 3],
                 v: &[Vec3],
                 props: &mut Vec<PropertyDef>,
                 cols: &mut Vec<PropertyData>| {
        for (k, name) in names.iter().enumerate() {
            props.push(scalar(name, ScalarType::F32));
            cols.push(PropertyData::Scalar(Column::F32(
                v.iter().map(|p| p[k]).collect(),
            )));
        }
    };
    axis3(["x", "y", "z"], &positions, &mut props, &mut cols);
    if let Some(normals) = &attributes.normals {
        axis3(["nx", "ny", "nz"], normals, &mut props, &mut cols);
    }
    if let Some(colors) = &attributes.colors {
        for (k, name) in ["red", "green", "blue", "alpha"].iter().enumerate() {
            props.push(scalar(name, ScalarType::U8));
            cols.push(PropertyData::Scalar(Column::U8(
                colors.iter().map(|c| c[k]).collect(),
            )));
        }
    }
    if let Some(uvs) = &attributes.uvs {
        for (k, name) in ["u", "v"].iter().enumerate() {
            props.push(scalar(name, ScalarType::F32));
            cols.push(PropertyData::Scalar(Column::F32(
                uvs.iter().map(|c| c[k]).collect(),
            )));
        }
    }
    let vertex = ElementData {
        def: ElementDef {
            name: "vertex".into(),
            count: n as u64,
            properties: props,
        },
        properties: cols,
    };
    let values = Column::I32(bytemuck::allocation::cast_vec(indices));
    let (rows, list, max_len) = match offsets {
        None => {
            let rows = values.len() / 3;
            (
                rows,
                ListColumn {
                    lengths: ListLengths::Fixed(3),
                    values,
                    rows,
                },
                3,
            )
        }
        Some(o) => {
            let max = o.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
            let l = ListColumn::from_offsets(o.iter().map(|&x| u64::from(x)).collect(), values);
            (l.rows, l, max)
        }
    };
    let count_type = if max_len <= 255 {
        ScalarType::U8
    } else {
        ScalarType::U32
    };
    let face = ElementData {
        def: ElementDef {
            name: "face".into(),
            count: rows as u64,
            properties: vec![PropertyDef::list(
                "vertex_indices",
                count_type,
                ScalarType::I32,
            )],
        },
        properties: vec![PropertyData::List(list)],
    };
    let mut face = face;
    if let Some(colors) = &face_colors {
        let opaque = colors.iter().all(|c| c[3] == 255);
        let names = ["red", "green", "blue", "alpha"];
        for (k, name) in names.iter().enumerate().take(if opaque { 3 } else { 4 }) {
            face.def.properties.push(scalar(name, ScalarType::U8));
            face.properties.push(PropertyData::Scalar(Column::U8(
                colors.iter().map(|c| c[k]).collect(),
            )));
        }
    }
    let mut vertex = vertex;
    append(&mut vertex, rest.vertex, dropped);
    append(&mut face, rest.face, dropped);
    // A point cloud stays one: no face element the file did not have.
    let had_faces = header.elements.iter().any(|e| e.name == "face");
    let mut elements = vec![vertex];
    if had_faces || face.def.count > 0 {
        elements.push(face);
    }
    for e in rest.others {
        if e.def.name == "vertex" || e.def.name == "face" {
            dropped.push(format!("element {} (the mesh writes its own)", e.def.name));
        } else {
            elements.push(e);
        }
    }
    let mut h = Header::new(header.format);
    h.comments = header.comments.clone();
    h.obj_info = header.obj_info.clone();
    h.elements = elements.iter().map(|e| e.def.clone()).collect();
    Ok(PlyData {
        header: h,
        elements,
        warnings: Vec::new(),
    })
}

/// Degenerate faces and the file's normals against recomputed ones, for `info`.
pub struct Analysis {
    /// What tessellating the polygons would drop.
    pub tessellation: TessellationReport,
    /// The file's normals against recomputed ones, when it has normals.
    pub normals: Option<NormalsAgreement>,
    /// Closed (watertight, consistently wound), its pieces, and which way they face.
    pub surface: meshlight_mesh::Closure,
    /// What orienting at load (`orient = "auto"`, the default for render
    /// and view) does to the file's faces.
    pub orientation: meshlight_mesh::Orientation,
    /// Vertices (with a finite position) that no face uses.
    pub unreferenced_vertices: usize,
}

/// How far the file's own normals are from recomputed area-weighted ones.
pub struct NormalsAgreement {
    /// How many vertices were compared (both normals non-zero).
    pub compared: usize,
    /// The mean angle between the two, degrees.
    pub mean_degrees: f64,
    /// The 99th percentile of the angle, degrees.
    pub p99_degrees: f64,
    /// The largest angle, degrees.
    pub max_degrees: f64,
    /// Normals more than 90 degrees off (pointing the other way).
    pub flipped: usize,
}

/// Tessellates (moving, not copying, the buffers) to count degenerate faces, and
/// compares stored normals with recomputed ones. Vertices with a non-finite
/// position are left out, with the faces that use them.
///
/// # Errors
/// The mesh error, in words, when the PLY data does not make a mesh.
pub fn analyse(ply: PlyMesh) -> Result<Analysis, String> {
    let (mesh, _) = PolyMesh::from_ply_skipping_non_finite(ply).map_err(|e| e.to_string())?;
    let normals = mesh.attributes.normals.as_ref().map(|stored| {
        let computed = vertex_normals(mesh.positions(), mesh.faces(), NormalWeighting::Area);
        agreement(stored, &computed.normals)
    });
    let surface = meshlight_mesh::closure(mesh.positions(), mesh.faces());
    let orientation = meshlight_mesh::plan_orientation(
        mesh.positions(),
        mesh.faces(),
        mesh.attributes.normals.as_deref(),
    )
    .report;
    let unreferenced_vertices = if mesh.face_count() == 0 {
        0
    } else {
        meshlight_mesh::used_vertices(mesh.positions().len(), mesh.face_indices())
            .iter()
            .filter(|&&u| !u)
            .count()
    };
    let (_, tessellation) = tessellate(mesh);
    Ok(Analysis {
        tessellation,
        normals,
        surface,
        orientation,
        unreferenced_vertices,
    })
}

fn agreement(stored: &[Vec3], computed: &[Vec3]) -> NormalsAgreement {
    let mut angles: Vec<f64> = stored
        .iter()
        .zip(computed)
        .filter_map(|(s, c)| {
            s.try_normalize()
                .map(|s| f64::from(s.angle_between(*c).to_degrees()))
        })
        .filter(|a| a.is_finite())
        .collect();
    angles.sort_by(f64::total_cmp);
    let n = angles.len();
    let pick = |q: f64| {
        if n == 0 {
            0.0
        } else {
            angles[((n - 1) as f64 * q).round() as usize]
        }
    };
    NormalsAgreement {
        compared: n,
        mean_degrees: if n == 0 {
            0.0
        } else {
            angles.iter().sum::<f64>() / n as f64
        },
        p99_degrees: pick(0.99),
        max_degrees: pick(1.0),
        flipped: angles.iter().filter(|&&a| a > 90.0).count(),
    }
}
