//! The mesh side of `convert` and `info`: tessellation, normals, and writing
//! a mesh back as PLY.

use web_time::Instant;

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
    /// The file's own normals, or none when it has none: nothing about
    /// the normals changes (`convert --orient auto` alone changes only the
    /// winding).
    AsIs,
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
    /// Where the written mesh names or stores something differently from
    /// the file (a type that cannot hold the values, float colours written
    /// from their 8-bit values), in words, for a note.
    pub changed: Vec<String>,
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
        changed: Vec::new(),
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
        NormalsChoice::Keep | NormalsChoice::AsIs if had_normals => {
            report.normals = "kept from the file";
            None
        }
        NormalsChoice::AsIs => None,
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
    let data = to_ply(
        header,
        mesh,
        rest,
        &mut report.not_written,
        &mut report.changed,
    )?;
    Ok((data, report))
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

/// A colour group as the file has it: `red green blue [alpha]` or the
/// `diffuse_` ones, and their type.
#[derive(Clone, Copy)]
struct ColorLayout {
    prefix: &'static str,
    alpha: bool,
    ty: ScalarType,
}

/// How the input names and types what the mesh pipeline writes back, so
/// the output keeps it: element names, coordinate and normal types, the
/// colour and texture-coordinate groups, the face list's name and types.
struct FileLayout {
    vertex: String,
    position: ScalarType,
    normal: ScalarType,
    color: Option<ColorLayout>,
    uv: [String; 2],
    uv_ty: ScalarType,
    face: String,
    index_name: String,
    index_types: Option<(ScalarType, ScalarType)>,
    face_color: Option<ColorLayout>,
}

impl FileLayout {
    fn of(header: &Header) -> FileLayout {
        let element = |names: &[&str]| {
            names
                .iter()
                .find_map(|n| header.elements.iter().find(|e| e.name == *n))
        };
        let vertex = element(&["vertex", "point", "vertices", "points"]);
        let face = element(&["face", "faces"]);
        let scalar_of = |e: Option<&ElementDef>, n: &str| {
            e.and_then(|e| e.properties.iter().find(|p| p.name == n))
                .and_then(|p| match p.ty {
                    meshlight_ply::PropertyType::Scalar(t) => Some(t),
                    meshlight_ply::PropertyType::List { .. } => None,
                })
        };
        let color = |e: Option<&ElementDef>| {
            ["", "diffuse_"].into_iter().find_map(|prefix| {
                let ty = scalar_of(e, &format!("{prefix}red"))?;
                scalar_of(e, &format!("{prefix}green"))?;
                scalar_of(e, &format!("{prefix}blue"))?;
                Some(ColorLayout {
                    prefix,
                    alpha: scalar_of(e, &format!("{prefix}alpha")).is_some(),
                    ty,
                })
            })
        };
        let uv = [
            ["u", "v"],
            ["s", "t"],
            ["texture_u", "texture_v"],
            ["texture_s", "texture_t"],
        ]
        .into_iter()
        .find(|g| g.iter().all(|n| scalar_of(vertex, n).is_some()))
        .unwrap_or(["u", "v"]);
        let index = face.and_then(|f| {
            f.properties
                .iter()
                .find(|p| p.name == "vertex_indices" || p.name == "vertex_index")
        });
        FileLayout {
            vertex: vertex.map_or("vertex".into(), |e| e.name.clone()),
            position: scalar_of(vertex, "x").unwrap_or(ScalarType::F32),
            normal: scalar_of(vertex, "nx").unwrap_or(ScalarType::F32),
            color: color(vertex),
            uv_ty: scalar_of(vertex, uv[0]).unwrap_or(ScalarType::F32),
            uv: uv.map(str::to_owned),
            face: face.map_or("face".into(), |e| e.name.clone()),
            index_name: index.map_or("vertex_indices".into(), |p| p.name.clone()),
            index_types: index.and_then(|p| match p.ty {
                meshlight_ply::PropertyType::List { count, item } => Some((count, item)),
                meshlight_ply::PropertyType::Scalar(_) => None,
            }),
            face_color: color(face),
        }
    }
}

/// Float columns of `k`-th components in the file's float type (f32 or
/// f64); any other type is written as float, and said in `changed`.
fn float_columns<const N: usize>(
    names: [&str; N],
    values: &[[f32; N]],
    ty: ScalarType,
    what: &str,
    props: &mut Vec<PropertyDef>,
    cols: &mut Vec<PropertyData>,
    changed: &mut Vec<String>,
) {
    let ty = match ty {
        ScalarType::F32 | ScalarType::F64 => ty,
        other => {
            changed.push(format!("{what} written as float (the file has {other})"));
            ScalarType::F32
        }
    };
    for (k, name) in names.iter().enumerate() {
        props.push(scalar(name, ty));
        cols.push(PropertyData::Scalar(if ty == ScalarType::F64 {
            Column::F64(values.iter().map(|p| f64::from(p[k])).collect())
        } else {
            Column::F32(values.iter().map(|p| p[k]).collect())
        }));
    }
}

/// A colour group's columns from RGBA bytes, in the file's names and type:
/// uchar exactly; float as byte / 255 (said in `changed`, since the file's
/// floats were read to 8 bits); alpha only when the file has it, or when
/// some colour is not opaque.
fn color_columns(
    colors: &[[u8; 4]],
    layout: Option<ColorLayout>,
    what: &str,
    props: &mut Vec<PropertyDef>,
    cols: &mut Vec<PropertyData>,
    changed: &mut Vec<String>,
) {
    let l = layout.unwrap_or(ColorLayout {
        prefix: "",
        alpha: false,
        ty: ScalarType::U8,
    });
    let alpha = l.alpha || colors.iter().any(|c| c[3] != 255);
    let ty = match l.ty {
        ScalarType::U8 => ScalarType::U8,
        ScalarType::F32 | ScalarType::F64 => {
            changed.push(format!(
                "{what} colours written as {} from their 8-bit values (byte / 255)",
                l.ty
            ));
            l.ty
        }
        other => {
            changed.push(format!(
                "{what} colours written as uchar (the file has {other})"
            ));
            ScalarType::U8
        }
    };
    for (k, channel) in ["red", "green", "blue", "alpha"].iter().enumerate() {
        if k == 3 && !alpha {
            continue;
        }
        props.push(scalar(&format!("{}{channel}", l.prefix), ty));
        let bytes = colors.iter().map(|c| c[k]);
        cols.push(PropertyData::Scalar(match ty {
            ScalarType::F32 => Column::F32(bytes.map(|b| f32::from(b) / 255.0).collect()),
            ScalarType::F64 => Column::F64(bytes.map(|b| f64::from(b) / 255.0).collect()),
            _ => Column::U8(bytes.collect()),
        }));
    }
}

/// A mesh as PLY elements, named and typed as the input has them where the
/// values allow (see [`FileLayout`]): the vertex element (x y z, then
/// normals, the colour group and the texture coordinates when present) and
/// the face element (the index list, then the face colours). What cannot
/// keep the file's form is said in `changed`.
fn to_ply(
    header: &Header,
    mesh: MeshBuffers,
    rest: Rest,
    dropped: &mut Vec<String>,
    changed: &mut Vec<String>,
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
    let layout = FileLayout::of(header);
    let mut props = Vec::new();
    let mut cols = Vec::new();
    let p3: &[[f32; 3]] = bytemuck::cast_slice(&positions);
    float_columns(
        ["x", "y", "z"],
        p3,
        layout.position,
        "x y z",
        &mut props,
        &mut cols,
        changed,
    );
    if let Some(normals) = &attributes.normals {
        float_columns(
            ["nx", "ny", "nz"],
            bytemuck::cast_slice(normals),
            layout.normal,
            "nx ny nz",
            &mut props,
            &mut cols,
            changed,
        );
    }
    if let Some(colors) = &attributes.colors {
        color_columns(
            colors,
            layout.color,
            "vertex",
            &mut props,
            &mut cols,
            changed,
        );
    }
    if let Some(uvs) = &attributes.uvs {
        let [u, v] = &layout.uv;
        float_columns(
            [u.as_str(), v.as_str()],
            bytemuck::cast_slice(uvs),
            layout.uv_ty,
            "texture coordinates",
            &mut props,
            &mut cols,
            changed,
        );
    }
    let vertex = ElementData {
        def: ElementDef {
            name: layout.vertex.clone(),
            count: n as u64,
            properties: props,
        },
        properties: cols,
    };
    let (rows, max_len) = match &offsets {
        None => (indices.len() / 3, 3u64),
        Some(o) => {
            let max = o.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
            (o.len() - 1, u64::from(max))
        }
    };
    // The file's list types when they hold these faces; else uchar (or
    // uint) counts and int indices, said in `changed`.
    let fits = |t: ScalarType, v: u64| {
        t.int_range()
            .is_some_and(|(lo, hi)| lo <= 0 && v <= u64::try_from(hi).unwrap_or(0))
    };
    let default_count = if max_len <= 255 {
        ScalarType::U8
    } else {
        ScalarType::U32
    };
    let (count_type, item_type) = match layout.index_types {
        Some((c, i)) => {
            let c = if fits(c, max_len) {
                c
            } else {
                changed.push(format!(
                    "face list counts written as {default_count} (the file's {c} cannot hold {max_len})"
                ));
                default_count
            };
            let i = if fits(i, n.saturating_sub(1) as u64) {
                i
            } else {
                changed.push(format!(
                    "face indices written as int (the file's {i} cannot hold {})",
                    n.saturating_sub(1)
                ));
                ScalarType::I32
            };
            (c, i)
        }
        None => (default_count, ScalarType::I32),
    };
    let values = index_column(indices, item_type);
    let list = match offsets {
        None => ListColumn {
            lengths: ListLengths::Fixed(3),
            values,
            rows,
        },
        Some(o) => ListColumn::from_offsets(o.iter().map(|&x| u64::from(x)).collect(), values),
    };
    let mut face = ElementData {
        def: ElementDef {
            name: layout.face.clone(),
            count: rows as u64,
            properties: vec![PropertyDef::list(&layout.index_name, count_type, item_type)],
        },
        properties: vec![PropertyData::List(list)],
    };
    if let Some(colors) = &face_colors {
        let (mut p, mut c) = (Vec::new(), Vec::new());
        color_columns(colors, layout.face_color, "face", &mut p, &mut c, changed);
        face.def.properties.extend(p);
        face.properties.extend(c);
    }
    let mut vertex = vertex;
    append(&mut vertex, rest.vertex, dropped);
    append(&mut face, rest.face, dropped);
    // A point cloud stays one: no face element the file did not have.
    let had_faces = header.elements.iter().any(|e| e.name == layout.face);
    let mut elements = vec![vertex];
    if had_faces || face.def.count > 0 {
        elements.push(face);
    }
    for e in rest.others {
        if e.def.name == layout.vertex || e.def.name == layout.face {
            dropped.push(format!("element {} (the mesh writes its own)", e.def.name));
        } else {
            elements.push(e);
        }
    }
    // A property written with the file's name and type keeps its spelling
    // of the type (uint8, float32).
    for e in &mut elements {
        let Some(file) = header.elements.iter().find(|f| f.name == e.def.name) else {
            continue;
        };
        for p in &mut e.def.properties {
            if let Some(fp) = file
                .properties
                .iter()
                .find(|f| f.name == p.name && f.ty == p.ty)
            {
                p.spelling = fp.spelling;
            }
        }
    }
    let mut h = Header::new(header.format);
    h.comments = header.comments.clone();
    h.obj_info = header.obj_info.clone();
    h.crlf = header.crlf;
    h.elements = elements.iter().map(|e| e.def.clone()).collect();
    Ok(PlyData {
        header: h,
        elements,
        warnings: Vec::new(),
    })
}

/// The face indices in the list's item type (each checked to fit by the
/// caller).
fn index_column(indices: Vec<u32>, ty: ScalarType) -> Column {
    match ty {
        ScalarType::U32 => Column::U32(indices),
        ScalarType::I32 => Column::I32(bytemuck::allocation::cast_vec(indices)),
        ScalarType::U16 => Column::U16(indices.iter().map(|&i| i as u16).collect()),
        ScalarType::I16 => Column::I16(indices.iter().map(|&i| i as i16).collect()),
        ScalarType::U8 => Column::U8(indices.iter().map(|&i| i as u8).collect()),
        ScalarType::I8 => Column::I8(indices.iter().map(|&i| i as i8).collect()),
        ScalarType::F32 | ScalarType::F64 => Column::I32(bytemuck::allocation::cast_vec(indices)),
    }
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
    let plan = meshlight_mesh::plan_orientation(
        mesh.positions(),
        mesh.faces(),
        mesh.attributes.normals.as_deref(),
    );
    // The file's own surface: the plan's when it flips nothing (one edge
    // pass for both), else a closure check of the faces as they are.
    let surface = if plan.flip.is_empty() {
        plan.closure
    } else {
        meshlight_mesh::closure(mesh.positions(), mesh.faces())
    };
    let orientation = plan.report;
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
