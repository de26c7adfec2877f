//! What `meshlight info` says of a file, as text and as JSON: the header,
//! the mesh summary and the surface analysis ([`analyse`]). Words and
//! values only: the front end prints them.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use meshlight_formats::{Format, Loaded};
use meshlight_ply::{Header, PlyMesh, PropertyType, ReadOptions, Warning};
use serde_json::{Value, json};

use crate::{Analysis, analyse};

/// The mesh summary, from the loaded data.
pub struct Summary {
    /// Vertices in the file.
    pub vertices: usize,
    /// Faces in the file.
    pub faces: usize,
    /// Triangles the faces and strips make.
    pub triangles: u64,
    /// Triangles from triangle strips.
    pub strip_triangles: usize,
    /// How many faces have each corner count.
    pub face_sizes: BTreeMap<usize, u64>,
    /// The finite vertices' bounding box (min, max).
    pub bbox: Option<([f32; 3], [f32; 3])>,
    /// Whether the vertices have normals (not all of them (0, 0, 0)).
    pub normals: bool,
    /// Whether they have normals that are all (0, 0, 0), which count as none.
    pub zero_normals: bool,
    /// Whether the vertices have colours.
    pub colors: bool,
    /// Whether the vertices have texture coordinates.
    pub uvs: bool,
    /// Whether the faces have colours.
    pub face_colors: bool,
    /// The texture images read: name, width, height.
    pub textures: Vec<(String, u32, u32)>,
    /// Vertices with a NaN or infinite coordinate (skipped when drawing).
    pub non_finite: usize,
    /// A cloud's points at exactly (0, 0, 0) that are invalid depth samples
    /// (skipped when drawing unless the scene keeps them).
    pub origin_points: usize,
}

impl Summary {
    /// A point cloud: vertices and no face or strip that uses them.
    fn is_points(&self) -> bool {
        self.faces == 0 && self.strip_triangles == 0
    }

    /// The vertices that can be drawn as points.
    fn points(&self) -> usize {
        self.vertices - self.non_finite
    }

    fn of(m: &PlyMesh) -> Summary {
        Summary {
            non_finite: m
                .positions
                .iter()
                .filter(|p| !p.iter().all(|c| c.is_finite()))
                .count(),
            vertices: m.positions.len(),
            origin_points: if m.faces.is_empty() && m.strip_triangles.is_empty() {
                meshlight_mesh::origin_samples(bytemuck::cast_slice(&m.positions)).unwrap_or(0)
            } else {
                0
            },
            faces: m.faces.len(),
            triangles: m.triangle_count(),
            strip_triangles: m.strip_triangles.len(),
            face_sizes: m.faces.size_histogram(),
            bbox: m.bounds(),
            normals: m.normals.is_some() && !m.zero_normals(),
            zero_normals: m.zero_normals(),
            colors: m.colors.is_some(),
            uvs: m.uvs.is_some(),
            face_colors: m.face_colors.is_some(),
            textures: m
                .textures
                .images
                .iter()
                .map(|t| (t.name.clone(), t.width, t.height))
                .collect(),
        }
    }
}

/// A splat scene's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct SplatSummary {
    /// How many splats.
    pub count: usize,
    /// The SH degree, 0 to 3.
    pub sh_degree: u32,
    /// The opacities' range after the sigmoid.
    pub opacity: (f32, f32),
    /// The scales' range after exp (every axis).
    pub scale: (f32, f32),
    /// Stored in PlayCanvas's compressed layout (decoded to be drawn).
    pub compressed: bool,
    /// The box of the finite centres.
    pub bbox: Option<([f32; 3], [f32; 3])>,
}

impl SplatSummary {
    fn of(g: &meshlight_splat::Gaussians, compressed: bool) -> SplatSummary {
        let range = |it: &mut dyn Iterator<Item = f32>| {
            it.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
        };
        SplatSummary {
            count: g.len(),
            sh_degree: g.sh_degree,
            opacity: range(&mut g.opacities.iter().copied()),
            scale: range(&mut g.scales.iter().flat_map(|s| s.to_array())),
            compressed,
            bbox: g
                .means
                .iter()
                .filter(|p| p.is_finite())
                .fold(None, |b: Option<(glam::Vec3, glam::Vec3)>, &p| {
                    Some(b.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
                })
                .map(|(lo, hi)| (lo.to_array(), hi.to_array())),
        }
    }
}

/// Everything `info` reports about one file.
pub struct Report {
    /// The file's display name.
    pub name: String,
    /// The format it was read as.
    pub format: Format,
    /// Its header (for another format than PLY, the header of its mesh
    /// view as a PLY file).
    pub header: Header,
    /// Another format's warnings, in words.
    pub notes: Vec<String>,
    /// What the file holds and is not drawn (a glTF's cameras, say).
    pub left_out: Vec<String>,
    /// The lines that belong to its format (groups, materials, solids).
    pub details: Vec<(String, String)>,
    /// The mesh summary.
    pub mesh: Summary,
    /// The reader's warnings.
    pub warnings: Vec<Warning>,
    /// Degenerate faces and normals agreement, or why the mesh could not be built.
    pub analysis: Result<Analysis, String>,
    /// For a splat scene (the header's vertex element has f_dc, opacity,
    /// scale and rot): its summary, or why it cannot be drawn.
    pub gaussians: Option<Result<SplatSummary, String>>,
}

impl Report {
    /// Reads a file of any format fully (header, body and mesh view) and
    /// analyses the mesh. The files a model names beside itself are not
    /// looked for (see [`Report::read_loaded`]).
    ///
    /// # Errors
    /// The reader's, naming the file.
    pub fn read(
        name: &str,
        bytes: &[u8],
        opts: &ReadOptions<'_>,
    ) -> Result<Report, meshlight_formats::Error> {
        Report::read_loaded(name, bytes, opts, |b, o| {
            meshlight_formats::read_mesh(b, Some(name), &meshlight_formats::no_side_files, o)
        })
    }

    /// As [`Report::read`], with `read` reading the mesh (and the files it
    /// names beside itself).
    ///
    /// # Errors
    /// `read`'s, naming the file.
    pub fn read_loaded(
        name: &str,
        bytes: &[u8],
        opts: &ReadOptions<'_>,
        read: impl FnOnce(&[u8], &ReadOptions<'_>) -> Result<Loaded, meshlight_formats::Error>,
    ) -> Result<Report, meshlight_formats::Error> {
        let Loaded {
            format,
            header,
            mesh,
            warnings,
            notes,
            left_out,
            details,
        } = read(bytes, opts).map_err(|e| e.with_path(name))?;
        let mut summary = Summary::of(&mesh);
        let analysis = analyse(mesh);
        // A splat scene is read again whole, for the properties the mesh
        // view leaves out.
        let compressed = meshlight_splat::compressed::is_compressed(&header.elements);
        let gaussians =
            (format == Format::Ply && crate::splats::is_splat_scene(&header)).then(|| {
                crate::splats::read_gaussians(bytes, opts)
                    .map(|(g, _)| SplatSummary::of(&g, compressed))
                    .map_err(|e| e.to_string())
            });
        // A compressed scene's positions are packed: the box is the decoded one.
        if let Some(Ok(g)) = &gaussians
            && compressed
        {
            summary.bbox = g.bbox;
            summary.non_finite = 0;
        }
        Ok(Report {
            name: name.to_owned(),
            format,
            header,
            notes,
            left_out,
            details,
            mesh: summary,
            warnings,
            analysis,
            gaussians,
        })
    }

    fn bbox(&self) -> Value {
        match self.mesh.bbox {
            Some((lo, hi)) => json!({ "min": lo, "max": hi }),
            None => Value::Null,
        }
    }

    /// (degenerate face count, analysis object, mesh error) for the JSON.
    fn analysis_json(&self) -> (Value, Value, Value) {
        match &self.analysis {
            Err(e) => (Value::Null, Value::Null, json!(e)),
            Ok(a) => {
                let t = &a.tessellation;
                let tess = json!({
                    "triangles": t.triangles,
                    "fans": t.fans,
                    "ear_clipped": t.ear_clipped,
                    "dropped_too_few_vertices": t.dropped_too_few_vertices,
                    "dropped_zero_area": t.dropped_zero_area,
                    "dropped_slivers": t.dropped_slivers,
                });
                let normals = a.normals.as_ref().map_or(Value::Null, |n| {
                    json!({
                        "compared": n.compared,
                        "mean_degrees": n.mean_degrees,
                        "p99_degrees": n.p99_degrees,
                        "max_degrees": n.max_degrees,
                        "flipped": n.flipped,
                    })
                });
                let c = &a.surface;
                let surface = json!({
                    "closed": c.closed,
                    "pieces": c.closed.then_some(c.pieces),
                    "inward_pieces": c.closed.then_some(c.inward_pieces),
                    "volume": c.closed.then_some(c.volume),
                });
                let o = &a.orientation;
                let orientation = json!({
                    "pieces": o.pieces,
                    "flipped_faces": o.flipped_faces,
                    "inconsistent_pieces": o.inconsistent_pieces,
                    "non_manifold_pieces": o.non_manifold_pieces,
                    "normals_disagree": o.normals_disagree,
                });
                (
                    json!(t.dropped_faces()),
                    json!({
                        "tessellation": tess,
                        "normals_agreement": normals,
                        "surface": surface,
                        "orientation": orientation,
                        "unreferenced_vertices": a.unreferenced_vertices,
                    }),
                    Value::Null,
                )
            }
        }
    }

    /// `mesh.gaussians` of the JSON: the splat summary, `{"error": ...}`,
    /// or null for a file that is no splat scene.
    fn gaussians_json(&self) -> Value {
        match &self.gaussians {
            None => Value::Null,
            Some(Err(e)) => json!({ "error": e }),
            Some(Ok(g)) => json!({
                "count": g.count,
                "sh_degree": g.sh_degree,
                "opacity": { "min": g.opacity.0, "max": g.opacity.1 },
                "scale": { "min": g.scale.0, "max": g.scale.1 },
                "compressed": g.compressed,
            }),
        }
    }

    /// The stable JSON interface (documented in the README).
    pub fn to_json(&self) -> Value {
        let elements: Vec<Value> = self
            .header
            .elements
            .iter()
            .map(|e| {
                let props: Vec<Value> = e
                    .properties
                    .iter()
                    .map(|p| match p.ty {
                        PropertyType::Scalar(t) => json!({ "name": p.name, "type": t.name() }),
                        PropertyType::List { count, item } => json!({
                            "name": p.name, "type": "list",
                            "count_type": count.name(), "item_type": item.name(),
                        }),
                    })
                    .collect();
                json!({ "name": e.name, "count": e.count, "properties": props })
            })
            .collect();
        let warnings: Vec<Value> = self
            .warnings
            .iter()
            .map(|w| {
                json!({
                    "message": w.kind.to_string(),
                    "line": w.location.line,
                    "offset": w.location.offset,
                    "occurrences": w.occurrences,
                    // The first places it happened (up to 10).
                    "places": w.places.iter().map(|l| json!({
                        "line": l.line,
                        "offset": l.offset,
                        "element": l.element,
                        "row": l.row,
                        "property": l.property,
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        let sizes: serde_json::Map<String, Value> = self
            .mesh
            .face_sizes
            .iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        let (degenerate, analysis, mesh_error) = self.analysis_json();
        json!({
            "file": self.name,
            "file_format": self.format.name(),
            "format": self.header.format.keyword(),
            "format_details": self.details.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "notes": self.notes,
            "left_out": self.left_out,
            "elements": elements,
            "comments": self.header.comments,
            "obj_info": self.header.obj_info,
            "warnings": warnings,
            "mesh": {
                "kind": if self.gaussians.is_some() {
                    "gaussians"
                } else if self.mesh.is_points() {
                    "points"
                } else {
                    "mesh"
                },
                "sh_degree": self.gaussians.as_ref().and_then(|g| g.as_ref().ok()).map(|g| g.sh_degree),
                "gaussians": self.gaussians_json(),
                "points": self.mesh.points(),
                "non_finite_vertices": self.mesh.non_finite,
                "origin_points": self.mesh.origin_points,
                "vertices": self.mesh.vertices,
                "faces": self.mesh.faces,
                "triangles": self.mesh.triangles,
                "strip_triangles": self.mesh.strip_triangles,
                "face_sizes": sizes,
                "bbox": self.bbox(),
                "normals": self.mesh.normals,
                "zero_normals": self.mesh.zero_normals,
                "missing_axes": meshlight_ply::missing_axes(&self.header).map_or_else(Vec::new, |(_, m)| m),
                "colors": self.mesh.colors,
                "uvs": self.mesh.uvs,
                "face_colors": self.mesh.face_colors,
                "textures": self.mesh.textures.iter().map(|(n, w, h)| serde_json::json!({"name": n, "width": w, "height": h})).collect::<Vec<_>>(),
                "degenerate_faces": degenerate,
                "analysis": analysis,
                "mesh_error": mesh_error,
            },
        })
    }

    /// The readable report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let h = &self.header;
        let _ = writeln!(s, "file:     {}", self.name);
        if self.format == Format::Ply {
            let _ = writeln!(s, "format:   {} 1.0", h.format);
        } else {
            let _ = writeln!(s, "format:   {}", self.format);
            for (k, v) in &self.details {
                let _ = writeln!(s, "  {k}: {v}");
            }
        }
        for c in &h.comments {
            let _ = writeln!(s, "comment:  {c}");
        }
        for c in &h.obj_info {
            let _ = writeln!(s, "obj_info: {c}");
        }
        let _ = writeln!(
            s,
            "{}",
            if self.format == Format::Ply {
                "elements:"
            } else {
                "elements (as PLY would hold them):"
            }
        );
        for e in &h.elements {
            let _ = writeln!(s, "  {} {}", e.name, e.count);
            for p in &e.properties {
                let _ = match p.ty {
                    PropertyType::Scalar(t) => writeln!(s, "    {t} {}", p.name),
                    PropertyType::List { count, item } => {
                        writeln!(s, "    list {count} {item} {}", p.name)
                    }
                };
            }
        }
        let _ = writeln!(s, "warnings: {}", self.warnings.len());
        let m = &self.mesh;
        let _ = writeln!(s, "mesh:");
        match &self.gaussians {
            Some(Ok(g)) => {
                let layout = if g.compressed {
                    ", in PlayCanvas's compressed layout"
                } else {
                    ""
                };
                let _ = writeln!(
                    s,
                    "  kind:       gaussians (a 3D Gaussian Splatting scene{layout})"
                );
                let _ = writeln!(s, "  splats:     {}, SH degree {}", g.count, g.sh_degree);
                let _ = writeln!(
                    s,
                    "  opacity:    {:.4} to {:.4} (after the sigmoid)",
                    g.opacity.0, g.opacity.1
                );
                let _ = writeln!(
                    s,
                    "  scale:      {:.6} to {:.6} (after exp)",
                    g.scale.0, g.scale.1
                );
            }
            Some(Err(e)) => {
                let _ = writeln!(s, "  kind:       gaussians, which cannot be drawn: {e}");
            }
            None => {}
        }
        if m.is_points() {
            if self.gaussians.is_none() {
                let _ = writeln!(s, "  kind:       point cloud (no faces)");
            }
            let _ = writeln!(
                s,
                "  points:     {} ({} non-finite, skipped)",
                m.points(),
                m.non_finite
            );
            if m.origin_points > 0 {
                let _ = writeln!(
                    s,
                    "  origin:     {} points at exactly (0, 0, 0): invalid depth samples, skipped when drawing",
                    m.origin_points
                );
            }
        } else {
            let _ = writeln!(s, "  vertices:   {}", m.vertices);
            if m.non_finite > 0 {
                let _ = writeln!(
                    s,
                    "  non-finite: {} vertices (skipped, with the faces that use them)",
                    m.non_finite
                );
            }
            let _ = writeln!(s, "  faces:      {}", m.faces);
            let _ = writeln!(s, "  triangles:  {} (after fan splitting)", m.triangles);
        }
        if m.strip_triangles > 0 {
            let _ = writeln!(s, "  strip triangles: {}", m.strip_triangles);
        }
        let sizes: Vec<String> = m
            .face_sizes
            .iter()
            .map(|(k, v)| format!("{k}-gons: {v}"))
            .collect();
        if !sizes.is_empty() {
            let _ = writeln!(s, "  face sizes: {}", sizes.join(", "));
        }
        match m.bbox {
            Some((lo, hi)) => {
                let _ = writeln!(s, "  bbox:       min {lo:?} max {hi:?}");
            }
            None => {
                let _ = writeln!(s, "  bbox:       none");
            }
        }
        let flag = |b: bool| if b { "yes" } else { "no" };
        let _ = writeln!(
            s,
            "  normals: {}, colours: {}, uvs: {}, face colours: {}",
            if m.zero_normals {
                "all zero (ignored)"
            } else {
                flag(m.normals)
            },
            flag(m.colors),
            flag(m.uvs),
            flag(m.face_colors)
        );
        if !m.textures.is_empty() {
            let list: Vec<String> = m
                .textures
                .iter()
                .map(|(n, w, h)| format!("{n} ({w} x {h})"))
                .collect();
            let _ = writeln!(s, "  textures: {}", list.join(", "));
        }
        let packed = matches!(&self.gaussians, Some(Ok(g)) if g.compressed);
        match crate::check_positions(&self.header) {
            _ if packed => {}
            Err(e) => {
                let _ = writeln!(s, "  positions: {e}: render and view refuse it");
            }
            Ok(Some(note)) => {
                let _ = writeln!(s, "  positions: {note}");
            }
            Ok(None) => {}
        }
        match &self.analysis {
            Err(e) => {
                let _ = writeln!(s, "  mesh check: {e}");
            }
            // A cloud has no faces to tessellate and no surface to close.
            Ok(_) if m.is_points() => {}
            Ok(a) => {
                let t = &a.tessellation;
                let _ = writeln!(
                    s,
                    "  degenerate faces: {} ({} with fewer than 3 distinct vertices, {} with zero area)",
                    t.dropped_faces(),
                    t.dropped_too_few_vertices,
                    t.dropped_zero_area
                );
                let _ = writeln!(
                    s,
                    "  tessellation: {} triangles ({} fans, {} ear-clipped polygons, {} slivers dropped)",
                    t.triangles, t.fans, t.ear_clipped, t.dropped_slivers
                );
                let c = &a.surface;
                let _ = if c.closed {
                    writeln!(
                        s,
                        "  surface: closed, {} piece{}, {} facing inwards, volume {:.6}",
                        c.pieces,
                        if c.pieces == 1 { "" } else { "s" },
                        c.inward_pieces,
                        c.volume
                    )
                } else {
                    writeln!(
                        s,
                        "  surface: not closed (some edge is not shared by exactly two faces running it opposite ways)"
                    )
                };
                let o = &a.orientation;
                let _ = writeln!(
                    s,
                    "  orientation: {} piece{}; orient auto flips {} faces; {} non-orientable, {} with non-manifold edges, {} whose normals point against the winding",
                    o.pieces,
                    if o.pieces == 1 { "" } else { "s" },
                    o.flipped_faces,
                    o.inconsistent_pieces,
                    o.non_manifold_pieces,
                    o.normals_disagree
                );
                if a.unreferenced_vertices > 0 {
                    let _ = writeln!(
                        s,
                        "  unreferenced: {} vertices no face uses (left out of the framing)",
                        a.unreferenced_vertices
                    );
                }
                if let Some(n) = &a.normals {
                    let _ = writeln!(
                        s,
                        "  file normals vs recomputed (area-weighted): mean {:.3} deg, p99 {:.3}, max {:.3}, {} flipped of {}",
                        n.mean_degrees, n.p99_degrees, n.max_degrees, n.flipped, n.compared
                    );
                }
            }
        }
        s
    }
}
