//! Shading the visible samples and resolving them into 8-bit pixels.

use glam::{DVec3, Mat3, Vec3, Vec4};
use meshlight_shading::{Material, shade};
use rayon::prelude::*;

use crate::raster::{EMPTY, Visibility, facing_det};
use crate::{Image, RasterMesh, RenderSettings, ShadingMode};

/// Perspective-correct barycentric weights of the sample at NDC `(px, py)` in
/// the triangle with clip-space vertices `c` (homogeneous 2D: exact for any
/// triangle, clipped or not).
#[inline]
fn barycentrics(c: [Vec4; 3], px: f64, py: f64) -> Vec3 {
    let v = c.map(|c| DVec3::new(f64::from(c.x), f64::from(c.y), f64::from(c.w)));
    let q = DVec3::new(px, py, 1.0);
    let l = DVec3::new(
        v[1].cross(v[2]).dot(q),
        v[2].cross(v[0]).dot(q),
        v[0].cross(v[1]).dot(q),
    );
    let sum = l.x + l.y + l.z;
    if sum == 0.0 || !sum.is_finite() {
        return Vec3::splat(1.0 / 3.0);
    }
    (l / sum).as_vec3()
}

struct Context<'a> {
    mesh: &'a RasterMesh<'a>,
    settings: &'a RenderSettings,
    vis: &'a Visibility,
    normal_matrix: Mat3,
    use_colors: bool,
}

impl Context<'_> {
    fn material_at(&self, weights: Vec3, tri: [usize; 3]) -> Material {
        match self.mesh.colors {
            Some(colors) if self.use_colors => {
                let c = |i: usize| {
                    let [r, g, b, _] = colors[i];
                    Vec3::new(f32::from(r), f32::from(g), f32::from(b)) / 255.0
                };
                let col = weights.x * c(tri[0]) + weights.y * c(tri[1]) + weights.z * c(tri[2]);
                self.settings.material.with_color(col)
            }
            _ => self.settings.material,
        }
    }

    fn world_normal(&self, n: Vec3) -> Vec3 {
        (self.normal_matrix * n).normalize_or_zero()
    }

    /// The linear colour of sample (x, y).
    fn sample(&self, x: u32, y: u32) -> Vec3 {
        let vis = self.vis;
        let id = vis.ids[y as usize * vis.width as usize + x as usize];
        let s = self.settings;
        if id == EMPTY {
            return s.background;
        }
        let t = id as usize;
        let idx = self.mesh.indices;
        let tri = [
            idx[3 * t] as usize,
            idx[3 * t + 1] as usize,
            idx[3 * t + 2] as usize,
        ];
        let c = tri.map(|i| vis.clip[i]);
        let px = (f64::from(x) + 0.5) / f64::from(vis.width) * 2.0 - 1.0;
        let py = 1.0 - (f64::from(y) + 0.5) / f64::from(vis.height) * 2.0;
        let bary = barycentrics(c, px, py);
        let back = facing_det(c) < 0.0;
        let flip = if s.two_sided && back { -1.0 } else { 1.0 };
        let p = self.mesh.positions;
        let model = s.model;
        let world = |q: Vec3| model.transform_point3(q);
        match s.shading {
            ShadingMode::Flat => {
                let third = Vec3::splat(1.0 / 3.0);
                let n = match self.mesh.flat_normals {
                    Some(ns) => ns[t],
                    None => (p[tri[1]] - p[tri[0]]).cross(p[tri[2]] - p[tri[0]]),
                };
                let at = match self.mesh.flat_points {
                    Some(ps) => ps[t],
                    None => (p[tri[0]] + p[tri[1]] + p[tri[2]]) / 3.0,
                };
                let at = world(at);
                let n = flip * self.world_normal(n);
                let material = self.material_at(third, tri);
                let v = s.camera.view_vector(at);
                shade(&s.lights, at, n, v, &material, s.specular)
            }
            ShadingMode::Gouraud => {
                let normals = self.mesh.normals.unwrap_or_default();
                let mut sum = Vec3::ZERO;
                for (k, &i) in tri.iter().enumerate() {
                    let at = world(p[i]);
                    let n = flip * self.world_normal(normals[i]);
                    let mut w = Vec3::ZERO;
                    w[k] = 1.0;
                    let material = self.material_at(w, tri);
                    let v = s.camera.view_vector(at);
                    sum += bary[k] * shade(&s.lights, at, n, v, &material, s.specular);
                }
                sum
            }
            ShadingMode::Phong => {
                let normals = self.mesh.normals.unwrap_or_default();
                let obj = bary.x * p[tri[0]] + bary.y * p[tri[1]] + bary.z * p[tri[2]];
                let n =
                    bary.x * normals[tri[0]] + bary.y * normals[tri[1]] + bary.z * normals[tri[2]];
                let at = world(obj);
                let n = flip * self.world_normal(n);
                let material = self.material_at(bary, tri);
                let v = s.camera.view_vector(at);
                shade(&s.lights, at, n, v, &material, s.specular)
            }
        }
    }
}

/// Shades every sample, averages each pixel's samples, applies gamma and
/// rounds to 8 bits.
pub(crate) fn resolve(mesh: &RasterMesh<'_>, settings: &RenderSettings, vis: &Visibility) -> Image {
    let (w, h, s) = (settings.width, settings.height, settings.samples);
    let model3 = Mat3::from_mat4(settings.model);
    let normal_matrix = if model3.determinant().abs() > f32::MIN_POSITIVE {
        model3.inverse().transpose()
    } else {
        Mat3::IDENTITY
    };
    let ctx = Context {
        mesh,
        settings,
        vis,
        normal_matrix,
        use_colors: settings.vertex_colors && mesh.colors.is_some(),
    };
    let inv_gamma = if settings.gamma > 0.0 && settings.gamma.is_finite() {
        1.0 / settings.gamma
    } else {
        1.0
    };
    let scale = 1.0 / (s * s) as f32;
    let mut rgba = vec![0u8; w as usize * h as usize * 4];
    rgba.par_chunks_mut(w as usize * 4)
        .enumerate()
        .for_each_init(
            || vec![Vec3::ZERO; w as usize],
            |acc, (y, row)| {
                acc.fill(Vec3::ZERO);
                for sy in 0..s {
                    let ys = y as u32 * s + sy;
                    for (x, a) in acc.iter_mut().enumerate() {
                        for sx in 0..s {
                            *a += ctx.sample(x as u32 * s + sx, ys);
                        }
                    }
                }
                for (px, a) in row.chunks_exact_mut(4).zip(acc.iter()) {
                    let c = (*a * scale).clamp(Vec3::ZERO, Vec3::ONE);
                    let c = if inv_gamma == 1.0 {
                        c
                    } else {
                        c.powf(inv_gamma)
                    };
                    let q = (c * 255.0).round();
                    px[0] = q.x as u8;
                    px[1] = q.y as u8;
                    px[2] = q.z as u8;
                    px[3] = 255;
                }
            },
        );
    Image {
        width: w,
        height: h,
        rgba,
    }
}
