//! What the viewer draws over the mesh from its state: the light gizmos and
//! their handles, and the lighting inspector at the picked point.

use glam::{Mat3, Vec3};
use meshlight_raster::RenderSettings;
use meshlight_shading::Material;

use crate::state::{Handle, Viewer};
use crate::{
    Inspection, Segment, handle_reach, inspect, light_gizmo_at, light_handle_at, spot_aim_handle,
};

fn lerp3(v: [Vec3; 3], b: Vec3) -> Vec3 {
    v[0] * b.x + v[1] * b.y + v[2] * b.z
}

fn rgba(c: Vec3) -> [u8; 4] {
    let c = c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0;
    [c.x as u8, c.y as u8, c.z as u8, 255]
}

impl Viewer {
    /// Each light's handles in the world, and the gizmo segments.
    #[must_use]
    pub fn gizmos(&self, settings: &RenderSettings) -> (Vec<(usize, Handle, Vec3)>, Vec<Segment>) {
        let mut handles = Vec::new();
        let mut segs = Vec::new();
        let Some((_, center, radius)) = self.frame() else {
            return (handles, segs);
        };
        for (i, l) in settings.lights.iter().enumerate() {
            let bright = l.intensity / l.intensity.max_element().max(1e-6);
            let mut color = rgba(bright * 0.6 + Vec3::splat(0.4));
            if self.dragging.is_some_and(|(k, _)| k == i) {
                color = [255, 255, 0, 255];
            }
            // A directional light's handle comes in until the view shows it.
            let aspect = settings.width as f32 / settings.height.max(1) as f32;
            let reach = handle_reach(l, center, radius, &settings.camera, aspect);
            segs.extend(light_gizmo_at(l, center, radius, color, reach));
            handles.push((
                i,
                Handle::Position,
                light_handle_at(l, center, radius, reach),
            ));
            if let Some(aim) = spot_aim_handle(l, radius) {
                handles.push((i, Handle::Aim, aim));
            }
        }
        (handles, segs)
    }

    /// The inspector's numbers at the picked point, and its vectors.
    #[must_use]
    pub fn inspection(&self, settings: &RenderSettings) -> Option<(Inspection, Vec<Segment>)> {
        let p = self.picked?;
        let m = self.mesh.as_ref()?;
        let prepared = &m.loaded.prepared;
        if prepared.primitive == meshlight_pipeline::Primitive::Points {
            return self.inspect_point(settings, p.triangle);
        }
        let tri = prepared.tri.triangles().get(p.triangle)?;
        let idx = tri.map(|i| i as usize);
        let pos = idx.map(|i| prepared.tri.positions[i]);
        let model = settings.model;
        let normal_matrix = Mat3::from_mat4(model).inverse().transpose();
        let face = normal_matrix * (pos[1] - pos[0]).cross(pos[2] - pos[0]);
        let flat = settings.shading == meshlight_raster::ShadingMode::Flat;
        let (point, normal) = if flat {
            let (n, c) = match &prepared.flat {
                Some((n, c)) => (n[p.triangle], c[p.triangle]),
                None => (
                    (pos[1] - pos[0]).cross(pos[2] - pos[0]),
                    (pos[0] + pos[1] + pos[2]) / 3.0,
                ),
            };
            (model.transform_point3(c), normal_matrix * n)
        } else {
            let n = prepared.normals.as_ref()?;
            (
                model.transform_point3(lerp3(pos, p.bary)),
                normal_matrix * lerp3(idx.map(|i| n[i]), p.bary),
            )
        };
        // Shadows are looked up where the sample lies (flat shading
        // evaluates the terms at the face's point, the visibility at the
        // sample's own, as the renderers do).
        let lookup = model.transform_point3(lerp3(pos, p.bary));
        // The ground has its own material, unless the vertex colours carry it.
        let ground = settings
            .ground
            .filter(|g| p.triangle >= g.first_triangle)
            .map(|g| g.material);
        let mut material: Material = ground.unwrap_or(settings.material);
        if ground.is_none()
            && settings.vertex_colors
            && let Some(cols) = &prepared.tri.attributes.colors
        {
            let c = idx.map(|i| unit_color(cols[i]));
            let color = if flat {
                (c[0] + c[1] + c[2]) / 3.0
            } else {
                lerp3(c, p.bary)
            };
            material = material.with_color(color);
        }
        // A textured face: the texel there is ρ_d (and ρ_a), sampled as
        // magnified (level 0): the inspector reads one point, not a pixel.
        if ground.is_none()
            && settings.textures
            && let (Some(set), Some(uvs)) = (&prepared.textures, &prepared.tri.attributes.uvs)
            && let Some(tex) = set.of_triangle(p.triangle)
        {
            let texel = tex.sample(
                lerp3(idx.map(|i| uvs[i].extend(0.0)), p.bary).truncate(),
                0.0,
            );
            material.diffuse = texel;
            if settings.texture_ambient {
                material.ambient = texel;
            }
        }
        self.inspect_at(settings, point, normal, face, &material, Some(lookup))
    }

    /// The inspector's numbers at a world point with its normal, face normal
    /// and material, and its vectors; with shadows, each light's visibility
    /// at `lookup` (the sample's world point; `None`: a point of a cloud,
    /// which receives no shadows).
    fn inspect_at(
        &self,
        settings: &RenderSettings,
        point: Vec3,
        normal: Vec3,
        face: Vec3,
        material: &Material,
        lookup: Option<Vec3>,
    ) -> Option<(Inspection, Vec<Segment>)> {
        let mut found = inspect(
            point,
            normal,
            face,
            &settings.camera,
            &settings.lights,
            material,
            settings.specular,
            settings.two_sided,
        );
        if let Some(at) = lookup.filter(|_| settings.shadows.is_some()) {
            match self.shadow_maps(settings) {
                Some(maps) => {
                    let seen: Vec<Option<f32>> = maps
                        .iter()
                        .map(|m| m.as_ref().map(|m| m.visibility(at, found.m)))
                        .collect();
                    found.with_visibility(&seen);
                }
                None => found.shadows_pending = true,
            }
        }
        let (_, _, radius) = self.frame()?;
        let segs = vectors(&found, point, 0.35 * radius, settings.specular);
        Some((found, segs))
    }

    /// The lighting inspector's numbers as TOML comments (a scene file
    /// ignores them), so a saved view records the equation at the clicked point.
    #[must_use]
    pub fn inspector_comments(&self) -> String {
        use std::fmt::Write;
        let (Some(p), Some(s)) = (self.picked, self.settings()) else {
            return String::new();
        };
        // A saved scene records the visibility too: its maps are waited for.
        let _ = self.shadow_maps_now(&s);
        let Some((i, _)) = self.inspection(&s) else {
            return String::new();
        };
        let v = |v: Vec3| format!("[{}, {}, {}]", v.x, v.y, v.z);
        let mut out = String::from(
            "\n# The lighting inspector at the clicked point (comments: not part of the scene).\n",
        );
        let _ = writeln!(out, "# pixel = [{}, {}]", p.pixel.0, p.pixel.1);
        let _ = writeln!(out, "# point = {}", v(i.point));
        let _ = writeln!(out, "# m = {}", v(i.m));
        let _ = writeln!(out, "# v = {}", v(i.v));
        for (k, l) in i.lights.iter().enumerate() {
            let _ = writeln!(
                out,
                "# light {}: s = {}, s.m = {}, specular cosine = {},{} ambient = {}, diffuse = {}, specular = {}",
                k + 1,
                l.s.map_or("none".into(), v),
                l.s_dot_m,
                l.specular_cos,
                l.visible
                    .map_or_else(String::new, |seen| format!(" visibility = {seen},")),
                v(l.terms.ambient),
                v(l.terms.diffuse),
                v(l.terms.specular)
            );
        }
        let _ = writeln!(out, "# sum = {}", v(i.sum));
        let _ = writeln!(out, "# clamped = {}", v(i.clamped));
        out
    }

    /// The inspector at point `i` of a cloud: its position, normal and colour
    /// (none for an unlit cloud: there is no equation to show).
    fn inspect_point(
        &self,
        settings: &RenderSettings,
        i: usize,
    ) -> Option<(Inspection, Vec<Segment>)> {
        let prepared = &self.mesh.as_ref()?.loaded.prepared;
        let n = prepared.normals.as_ref()?.get(i).copied()?;
        let model = settings.model;
        let normal_matrix = Mat3::from_mat4(model).inverse().transpose();
        let point = model.transform_point3(prepared.tri.positions[i]);
        let mut normal = normal_matrix * n;
        if settings.two_sided && normal.dot(settings.camera.view_vector(point)) < 0.0 {
            normal = -normal;
        }
        let mut material: Material = settings.material;
        if settings.vertex_colors
            && let Some(cols) = &prepared.tri.attributes.colors
        {
            material = material.with_color(unit_color(cols[i]));
        }
        self.inspect_at(settings, point, normal, normal, &material, None)
    }
}

/// A byte colour as the equation's `value / 255`.
fn unit_color([r, g, b, _]: [u8; 4]) -> Vec3 {
    Vec3::new(f32::from(r), f32::from(g), f32::from(b)) / 255.0
}

/// The inspector's vectors from the point: m, v, and each reaching light's s
/// and r (Phong) or h (Blinn-Phong), `len` long.
fn vectors(
    i: &Inspection,
    point: Vec3,
    len: f32,
    specular: meshlight_shading::SpecularModel,
) -> Vec<Segment> {
    let mut segs = vec![
        Segment {
            a: point,
            b: point + i.m * len,
            color: [255, 255, 255, 255],
        },
        Segment {
            a: point,
            b: point + i.v * len,
            color: [255, 220, 0, 255],
        },
    ];
    for l in &i.lights {
        if let Some(s) = l.s {
            segs.push(Segment {
                a: point,
                b: point + s * len,
                color: [255, 120, 40, 255],
            });
            let other = match specular {
                meshlight_shading::SpecularModel::Phong => l.r,
                meshlight_shading::SpecularModel::BlinnPhong => l.h,
            };
            segs.push(Segment {
                a: point,
                b: point + other * len * 0.8,
                color: [230, 80, 255, 255],
            });
        }
    }
    segs
}
