//! `meshlight info`: what a PLY file holds.

use std::fmt::Write as _;

use meshlight_ply::{Header, PlyMesh, PropertyType, ReadOptions, Warning, read_mesh};
use serde_json::{Value, json};

/// Everything `info` reports about one file.
pub struct Report {
    pub name: String,
    pub header: Header,
    pub mesh: PlyMesh,
    pub warnings: Vec<Warning>,
}

impl Report {
    /// Reads a file fully (header, body and mesh view).
    pub fn read(
        name: &str,
        bytes: &[u8],
        opts: &ReadOptions<'_>,
    ) -> Result<Report, meshlight_ply::Error> {
        let (header, mesh, warnings) = read_mesh(bytes, opts).map_err(|e| e.with_path(name))?;
        Ok(Report {
            name: name.to_owned(),
            header,
            mesh,
            warnings,
        })
    }

    fn bbox(&self) -> Value {
        match self.mesh.bounds() {
            Some((lo, hi)) => json!({ "min": lo, "max": hi }),
            None => Value::Null,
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
                })
            })
            .collect();
        let sizes: serde_json::Map<String, Value> = self
            .mesh
            .faces
            .size_histogram()
            .into_iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        json!({
            "file": self.name,
            "format": self.header.format.keyword(),
            "elements": elements,
            "comments": self.header.comments,
            "obj_info": self.header.obj_info,
            "warnings": warnings,
            "mesh": {
                "vertices": self.mesh.positions.len(),
                "faces": self.mesh.faces.len(),
                "triangles": self.mesh.triangle_count(),
                "strip_triangles": self.mesh.strip_triangles.len(),
                "face_sizes": sizes,
                "bbox": self.bbox(),
                "normals": self.mesh.normals.is_some(),
                "colors": self.mesh.colors.is_some(),
                "uvs": self.mesh.uvs.is_some(),
                "face_colors": self.mesh.face_colors.is_some(),
            },
        })
    }

    /// The readable report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let h = &self.header;
        let _ = writeln!(s, "file:     {}", self.name);
        let _ = writeln!(s, "format:   {} 1.0", h.format);
        for c in &h.comments {
            let _ = writeln!(s, "comment:  {c}");
        }
        for c in &h.obj_info {
            let _ = writeln!(s, "obj_info: {c}");
        }
        let _ = writeln!(s, "elements:");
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
        let _ = writeln!(s, "  vertices:   {}", m.positions.len());
        let _ = writeln!(s, "  faces:      {}", m.faces.len());
        let _ = writeln!(
            s,
            "  triangles:  {} (after fan splitting)",
            m.triangle_count()
        );
        if !m.strip_triangles.is_empty() {
            let _ = writeln!(s, "  strip triangles: {}", m.strip_triangles.len());
        }
        let sizes: Vec<String> = m
            .faces
            .size_histogram()
            .iter()
            .map(|(k, v)| format!("{k}-gons: {v}"))
            .collect();
        if !sizes.is_empty() {
            let _ = writeln!(s, "  face sizes: {}", sizes.join(", "));
        }
        match m.bounds() {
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
            flag(m.normals.is_some()),
            flag(m.colors.is_some()),
            flag(m.uvs.is_some()),
            flag(m.face_colors.is_some())
        );
        s
    }
}
