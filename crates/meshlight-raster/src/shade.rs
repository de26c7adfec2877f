//! Shading the visible samples and resolving them into 8-bit pixels.
//!
//! Samples are shaded row by row. Neighbouring samples mostly see the same
//! triangle, so each triangle's setup (its barycentric planes, world-space
//! vertices and normals, and for flat and Gouraud shading its colours) is
//! computed when a thread first meets it and kept in a small cache by id, for
//! the rest of the row and the rows after it. A setup depends only on its
//! triangle, so the image does not depend on what the cache holds.
//!
//! Phong samples wait in a [`Batch`] of 64 and are lit eight at a time by
//! [`BatchShader`]; Gouraud lights the vertices of the visible triangles
//! that way once, before the rows. Both give exactly the values of the scalar equation.

use glam::{DVec3, Mat3, Vec2, Vec3};
use meshlight_shading::{BATCH, Batch, BatchShader, Material, Texture, light_terms, shade_unit};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU8, Ordering};

use crate::raster::{BACK, EMPTY, ID_MASK, Visibility, each3};
use crate::shadow::{ShadowMap, fill_visible_batch};
use crate::{Image, MeshTexture, RasterMesh, RenderSettings, ShadingMode, encode_row};

struct Context<'a> {
    mesh: &'a RasterMesh<'a>,
    settings: &'a RenderSettings,
    vis: &'a Visibility,
    normal_matrix: Mat3,
    use_colors: bool,
    /// The camera's backward direction.
    back: Vec3,
    /// Gouraud: per vertex of a visible triangle, the equation's colour with
    /// its own normal, and (for two-sided lighting) with the flipped one.
    lit: [Vec<Vec3>; 2],
    /// The shadow maps (per light; empty without shadows).
    maps: &'a [Option<ShadowMap>],
    /// Flat and Gouraud with shadows: each light's terms are kept apart
    /// ([`Tri::split`]) so that each sample scales them by its visibility.
    split: bool,
    /// The mesh's textures, when they are drawn.
    texture: Option<MeshTexture<'a>>,
    /// NDC per sample along x and y (for the texture's level of detail).
    ndc_per_sample: [f64; 2],
}

/// One triangle, ready to shade any sample it covers.
struct Tri {
    id: u32,
    /// Homogeneous-2D barycentric planes: weight `i` at NDC `(x, y)` is
    /// `planes[i] · (x, y, 1)`, up to the common factor removed by normalising.
    /// Exact for any triangle, clipped or not.
    planes: [DVec3; 3],
    /// Phong: world-space vertices.
    points: [Vec3; 3],
    /// Phong: world-space vertex normals (not normalised), as the file has
    /// them.
    normals: [Vec3; 3],
    /// A back face (by its winding) lit two-sided: each sample's normal is
    /// turned towards the eye when it faces away ([`towards_eye`]).
    back: bool,
    /// Vertex colours (ρ_a and ρ_d) when they are used.
    colors: Option<[Vec3; 3]>,
    /// Flat: the face's colour. Gouraud: the vertices' colours.
    lit: [Vec3; 3],
    /// One of the ground's triangles (lit with its own material).
    ground: bool,
    /// Flat and Gouraud with shadows: per evaluation point (the face's, or
    /// each vertex), the ambient sum, then each light's direct part
    /// (diffuse + specular): `1 + lights` entries per point.
    split: Vec<Vec3>,
    /// Flat with shadows: the face's world normal (as lit).
    face_normal: Vec3,
    /// The triangle's texture (an index into the mesh's set), when drawn.
    texture: Option<u32>,
    /// Its vertices' texture coordinates.
    uvs: [Vec2; 3],
}

impl Tri {
    /// A cache slot that holds no triangle (its id is [`EMPTY`]'s).
    fn unset() -> Self {
        Tri {
            id: EMPTY,
            planes: [DVec3::ZERO; 3],
            points: [Vec3::ZERO; 3],
            normals: [Vec3::ZERO; 3],
            back: false,
            colors: None,
            lit: [Vec3::ZERO; 3],
            ground: false,
            split: Vec::new(),
            face_normal: Vec3::ZERO,
            texture: None,
            uvs: [Vec2::ZERO; 3],
        }
    }
}

impl Context<'_> {
    /// Vertex `i`'s world-space position, and its normal carried by the
    /// normal matrix (not normalised). The interpolation that follows
    /// commutes with these linear maps.
    fn world(&self, i: usize) -> [Vec3; 2] {
        let n = self.mesh.normals.map_or(Vec3::ZERO, |n| n[i]);
        world_vertex(self.settings, self.normal_matrix, self.mesh.positions[i], n)
    }

    fn world_normal(&self, n: Vec3) -> Vec3 {
        (self.normal_matrix * n).normalize_or_zero()
    }

    fn material(&self, color: Option<Vec3>) -> Material {
        match color {
            Some(c) => self.settings.material.with_color(c),
            None => self.settings.material,
        }
    }

    fn light(&self, at: Vec3, n: Vec3, color: Option<Vec3>) -> Vec3 {
        let s = self.settings;
        let v = s.camera.view_vector_with(at, self.back);
        shade_unit(&s.lights, at, n, v, &self.material(color), s.specular)
    }

    /// Whether triangle `t` is the ground's, with its own material.
    fn is_ground(&self, t: usize) -> bool {
        self.settings.ground.is_some_and(|g| t >= g.first_triangle)
    }

    /// Sets `out` up for triangle `id` (a slot of the row's cache, written
    /// in place: a returned `Tri` was copied twice on its way into the
    /// cache, and its `split` allocated anew for every triangle).
    fn setup_into(&self, id: u32, out: &mut Tri) {
        let s = self.settings;
        let t = (id & ID_MASK) as usize;
        let idx = self.mesh.indices;
        let tri = [
            idx[3 * t] as usize,
            idx[3 * t + 1] as usize,
            idx[3 * t + 2] as usize,
        ];
        let c = each3(tri, |i| {
            let c = self.vis.mvp * self.mesh.positions[i].extend(1.0);
            DVec3::new(f64::from(c.x), f64::from(c.y), f64::from(c.w))
        });
        let planes = [c[1].cross(c[2]), c[2].cross(c[0]), c[0].cross(c[1])];
        let back = s.two_sided && id & BACK != 0;
        let ground = self.is_ground(t);
        // Gouraud's colours are in its lit vertices already.
        let colors = match self.mesh.colors {
            Some(cols) if self.use_colors && s.shading != ShadingMode::Gouraud && !ground => {
                Some(each3(tri, |i| unit_color(cols[i])))
            }
            _ => None,
        };
        out.id = id;
        out.planes = planes;
        out.points = [Vec3::ZERO; 3];
        out.normals = [Vec3::ZERO; 3];
        out.back = back;
        out.colors = colors;
        out.lit = [Vec3::ZERO; 3];
        out.ground = ground;
        out.split.clear();
        out.face_normal = Vec3::ZERO;
        out.texture = None;
        if let Some(tex) = self.texture.filter(|_| !ground)
            && let Some(k) = tex.set.index_of(t)
        {
            out.texture = Some(k);
            out.uvs = each3(tri, |i| tex.uvs[i]);
            if s.shading != ShadingMode::Phong {
                self.setup_textured(tri, t, back, out);
                return;
            }
        }
        let ground_light = |at: Vec3, n: Vec3| {
            let g = s.ground.map_or(s.material, |g| g.material);
            let v = s.camera.view_vector_with(at, self.back);
            shade_unit(&s.lights, at, n, v, &g, s.specular)
        };
        match s.shading {
            ShadingMode::Flat => {
                let (at, n) = self.flat_face(tri, t, back);
                let color = colors.map(|c| (c[0] + c[1] + c[2]) / 3.0);
                out.lit[0] = if ground {
                    ground_light(at, n)
                } else {
                    self.light(at, n, color)
                };
                if self.split {
                    let m = if ground {
                        s.ground.map_or(s.material, |g| g.material)
                    } else {
                        self.material(color)
                    };
                    self.split_terms(at, n, &m, &mut out.split);
                    out.face_normal = n;
                    out.points = each3(tri, |i| self.world(i)[0]);
                }
            }
            ShadingMode::Gouraud if self.split => {
                let world = each3(tri, |i| self.world(i));
                out.points = each3(world, |w| w[0]);
                out.normals = each3(world, |w| w[1]);
                for (k, &i) in tri.iter().enumerate() {
                    let [at, n] = world[k];
                    let mut n = n.normalize_or_zero();
                    if back {
                        n = towards_eye(&s.camera, self.back, at, n);
                    }
                    let m = if ground {
                        s.ground.map_or(s.material, |g| g.material)
                    } else {
                        self.material(
                            self.mesh
                                .colors
                                .filter(|_| self.use_colors)
                                .map(|c| unit_color(c[i])),
                        )
                    };
                    self.split_terms(at, n, &m, &mut out.split);
                }
            }
            ShadingMode::Gouraud if ground => {
                out.lit = each3(tri, |i| {
                    let [at, n] = self.world(i);
                    let mut n = n.normalize_or_zero();
                    if back {
                        n = towards_eye(&s.camera, self.back, at, n);
                    }
                    ground_light(at, n)
                });
            }
            ShadingMode::Gouraud => {
                let lit = &self.lit[usize::from(back)];
                out.lit = each3(tri, |i| lit[i]);
            }
            ShadingMode::Phong => {
                let world = each3(tri, |i| self.world(i));
                out.points = each3(world, |w| w[0]);
                out.normals = each3(world, |w| w[1]);
            }
        }
    }

    /// Flat: where triangle `t` (vertices `tri`) evaluates the equation, in
    /// world space (its polygon's centroid, or its own), and its unit world
    /// normal there (turned towards the eye for a back face lit two-sided).
    fn flat_face(&self, tri: [usize; 3], t: usize, back: bool) -> (Vec3, Vec3) {
        let s = self.settings;
        let p = self.mesh.positions;
        let n = match self.mesh.flat_normals {
            Some(ns) => ns[t],
            None => (p[tri[1]] - p[tri[0]]).cross(p[tri[2]] - p[tri[0]]),
        };
        let at = s.model.transform_point3(match self.mesh.flat_points {
            Some(ps) => ps[t],
            None => (p[tri[0]] + p[tri[1]] + p[tri[2]]) / 3.0,
        });
        let mut n = self.world_normal(n);
        if back {
            n = towards_eye(&s.camera, self.back, at, n);
        }
        (at, n)
    }

    /// Flat and Gouraud on a textured triangle: per evaluation point (the
    /// face's, or each vertex) the terms the texel multiplies and the rest,
    /// per light ([`Context::textured_terms`]).
    fn setup_textured(&self, tri: [usize; 3], t: usize, back: bool, out: &mut Tri) {
        let s = self.settings;
        let world = each3(tri, |i| self.world(i));
        out.points = each3(world, |w| w[0]);
        out.normals = each3(world, |w| w[1]);
        if s.shading == ShadingMode::Flat {
            let (at, n) = self.flat_face(tri, t, back);
            out.face_normal = n;
            self.textured_terms(at, n, &mut out.split);
        } else {
            for [at, n] in world {
                let mut n = n.normalize_or_zero();
                if back {
                    n = towards_eye(&s.camera, self.back, at, n);
                }
                self.textured_terms(at, n, &mut out.split);
            }
        }
    }

    /// Appends, at a point, the two parts of the ambient sum (the one the
    /// texel multiplies as ρ_a, and the material's own) and each light's
    /// diffuse term with ρ_d = 1 and its specular term: `2 + 2 * lights`
    /// entries. The lecture's sum with the texel as ρ_d is then
    /// `texel * (a + Σ d_k) + a' + Σ s_k`, exactly (the equation is linear
    /// in ρ_a and ρ_d).
    fn textured_terms(&self, at: Vec3, n: Vec3, out: &mut Vec<Vec3>) {
        let s = self.settings;
        let v = s.camera.view_vector_with(at, self.back);
        let m = Material {
            ambient: Vec3::ONE,
            diffuse: Vec3::ONE,
            ..s.material
        };
        let first = out.len();
        out.push(Vec3::ZERO);
        out.push(Vec3::ZERO);
        for l in &s.lights {
            let t = light_terms(l, at, n, v, &m, s.specular);
            if s.texture_ambient {
                out[first] += t.ambient;
            } else {
                out[first + 1] += t.ambient * s.material.ambient;
            }
            out.push(t.diffuse);
            out.push(t.specular);
        }
    }

    /// The texture coordinates of NDC `(px, py)` on `t` (perspective
    /// correct) and the level of detail there: the coordinates' exact
    /// derivatives along one sample of x and y, from the same planes.
    fn uv_lod(&self, t: &Tri, tex: &Texture, px: f64, py: f64) -> (Vec2, f32) {
        let q = DVec3::new(px, py, 1.0);
        let uv = t.uvs.map(|u| u.as_dvec2());
        let l = t.planes.map(|p| p.dot(q));
        let sum = l[0] + l[1] + l[2];
        if !(sum != 0.0 && sum.is_finite()) {
            return ((t.uvs[0] + t.uvs[1] + t.uvs[2]) / 3.0, 0.0);
        }
        let num = uv[0] * l[0] + uv[1] * l[1] + uv[2] * l[2];
        let at = num / sum;
        let d = |axis: usize, step: f64| -> Vec2 {
            let dl = t.planes.map(|p| p[axis]);
            let dsum = dl[0] + dl[1] + dl[2];
            let dnum = uv[0] * dl[0] + uv[1] * dl[1] + uv[2] * dl[2];
            ((dnum * sum - num * dsum) / (sum * sum) * step).as_vec2()
        };
        let [sx, sy] = self.ndc_per_sample;
        let lod = tex.lod(d(0, sx), d(1, sy));
        (at.as_vec2(), lod)
    }

    /// The texel at NDC `(px, py)` on textured triangle `t`.
    #[inline]
    fn texel(&self, t: &Tri, k: u32, px: f64, py: f64) -> Vec3 {
        let Some(tex) = self.texture else {
            return Vec3::ONE;
        };
        let texture = &tex.set.textures[k as usize];
        let (uv, lod) = self.uv_lod(t, texture, px, py);
        texture.sample(uv, lod)
    }

    /// Flat and Gouraud on a textured triangle: the sample's colour from its
    /// texel and the kept terms, each light's scaled by its visibility.
    fn eval_textured(&self, t: &Tri, k: u32, px: f64, py: f64) -> Vec3 {
        let s = self.settings;
        let texel = self.texel(t, k, px, py);
        let b = Self::barycentrics(t, px, py);
        let flat = s.shading == ShadingMode::Flat;
        let per = 2 + 2 * s.lights.len();
        let term = |k: usize| kept_term(t, b, per, k, flat);
        let at = (!self.maps.is_empty()).then(|| self.visibility_point(t, b));
        let seen = |k: usize| -> f32 {
            match (self.maps.get(k), at) {
                (Some(Some(m)), Some((p, n))) => m.visibility(p, n),
                _ => 1.0,
            }
        };
        let (mut lit, mut rest) = (term(0), term(1));
        for k in 0..s.lights.len() {
            let v = seen(k);
            lit += term(2 + 2 * k) * v;
            rest += term(3 + 2 * k) * v;
        }
        (texel * lit + rest).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// The perspective-correct barycentric weights of NDC `(px, py)` on `t`.
    #[inline]
    fn barycentrics(t: &Tri, px: f64, py: f64) -> Vec3 {
        let q = DVec3::new(px, py, 1.0);
        let l = DVec3::new(t.planes[0].dot(q), t.planes[1].dot(q), t.planes[2].dot(q));
        let sum = l.x + l.y + l.z;
        if sum != 0.0 && sum.is_finite() {
            (l / sum).as_vec3()
        } else {
            Vec3::splat(1.0 / 3.0)
        }
    }

    /// Appends the ambient sum and each light's direct part at a point.
    fn split_terms(&self, at: Vec3, n: Vec3, m: &Material, out: &mut Vec<Vec3>) {
        let s = self.settings;
        let v = s.camera.view_vector_with(at, self.back);
        let first = out.len();
        out.push(Vec3::ZERO);
        for l in &s.lights {
            let t = light_terms(l, at, n, v, m, s.specular);
            out[first] += t.ambient;
            out.push(t.diffuse + t.specular);
        }
    }

    /// Flat and Gouraud with shadows: the world point at barycentric
    /// weights `b` on `t` and the normal its visibility is looked up with
    /// (the face's for flat shading, else the interpolated one, turned
    /// towards the eye on a back face).
    fn visibility_point(&self, t: &Tri, b: Vec3) -> (Vec3, Vec3) {
        let s = self.settings;
        let mix = |v: &[Vec3; 3]| b.x * v[0] + b.y * v[1] + b.z * v[2];
        let p = mix(&t.points);
        let n = if s.shading == ShadingMode::Flat {
            t.face_normal
        } else {
            let mut n = mix(&t.normals).normalize_or_zero();
            if t.back {
                n = towards_eye(&s.camera, self.back, p, n);
            }
            n
        };
        (p, n)
    }

    /// Flat and Gouraud with shadows: the sample's colour from the kept
    /// terms, each light's direct part scaled by its visibility at the
    /// sample's point, clamped.
    fn eval_split(&self, t: &Tri, px: f64, py: f64) -> Vec3 {
        let s = self.settings;
        let b = Self::barycentrics(t, px, py);
        let (p, n) = self.visibility_point(t, b);
        let per = 1 + s.lights.len();
        let flat = s.shading == ShadingMode::Flat;
        let term = |k: usize| kept_term(t, b, per, k, flat);
        let mut sum = term(0);
        for (k, m) in self.maps.iter().enumerate().take(s.lights.len()) {
            let seen = m.as_ref().map_or(1.0, |m| m.visibility(p, n));
            sum += term(1 + k) * seen;
        }
        for k in self.maps.len()..s.lights.len() {
            sum += term(1 + k);
        }
        sum.clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// Flat and Gouraud: the linear colour of the sample at NDC `(px, py)`
    /// on triangle `t`.
    #[inline]
    fn eval(&self, t: &Tri, px: f64, py: f64) -> Vec3 {
        if let Some(k) = t.texture {
            return self.eval_textured(t, k, px, py);
        }
        if self.split {
            return self.eval_split(t, px, py);
        }
        if self.settings.shading == ShadingMode::Flat {
            return t.lit[0];
        }
        let b = Self::barycentrics(t, px, py);
        b.x * t.lit[0] + b.y * t.lit[1] + b.z * t.lit[2]
    }

    /// Phong: the sample's world point, normal and colour, for the batch.
    #[inline]
    fn surface(t: &Tri, px: f64, py: f64) -> (Vec3, Vec3, Vec3) {
        let b = Self::barycentrics(t, px, py);
        let mix = |v: &[Vec3; 3]| b.x * v[0] + b.y * v[1] + b.z * v[2];
        let c = t.colors.as_ref().map_or(Vec3::ZERO, mix);
        (mix(&t.points), mix(&t.normals), c)
    }
}

/// Flat and Gouraud with kept terms (`per` of them per evaluation point):
/// term `k` at barycentric weights `b` on `t`, the face's own for flat
/// shading, else the vertices' mixed.
#[inline]
fn kept_term(t: &Tri, b: Vec3, per: usize, k: usize, flat: bool) -> Vec3 {
    if flat {
        t.split[k]
    } else {
        b.x * t.split[k] + b.y * t.split[per + k] + b.z * t.split[2 * per + k]
    }
}

/// Shades the waiting points and writes point `i`'s colour to
/// `out[slots[i] - base]`; the batch is left empty.
pub(crate) fn flush(
    shader: &BatchShader,
    batch: &mut Batch,
    slots: &[u32; BATCH],
    out: &mut [Vec3],
    base: usize,
) {
    shader.shade(batch);
    for (i, &at) in slots[..batch.len].iter().enumerate() {
        out[at as usize - base] = batch.result(i);
    }
    batch.len = 0;
}

/// Two-sided lighting of a back face: the normal `n` at world point `p`,
/// turned round when it faces away from the eye (the view vector `v` of
/// [`Camera::view_vector_with`]), kept when it faces the eye. A back face
/// is one by its winding, and the winding may be wrong where the normals
/// are right (a file wound clockwise): then the normals decide what is lit,
/// and a normal that faces the eye is never turned away from it.
#[inline]
pub(crate) fn towards_eye(
    camera: &meshlight_shading::Camera,
    back: Vec3,
    p: Vec3,
    n: Vec3,
) -> Vec3 {
    if n.dot(camera.view_vector_with(p, back)) < 0.0 {
        -n
    } else {
        n
    }
}

/// A vertex colour as ρ_a and ρ_d use it: `byte / 255`.
#[inline]
pub(crate) fn unit_color([r, g, b, _]: [u8; 4]) -> Vec3 {
    Vec3::new(f32::from(r), f32::from(g), f32::from(b)) / 255.0
}

/// A vertex in world space: its position, and its normal carried by the
/// normal matrix (not normalised).
#[inline]
fn world_vertex(settings: &RenderSettings, normal_matrix: Mat3, p: Vec3, n: Vec3) -> [Vec3; 2] {
    [settings.model.transform_point3(p), normal_matrix * n]
}

/// Gouraud: which vertices a visible triangle uses, per side: bit 1 when a
/// front face (or any face, for one-sided lighting) uses it, bit 2 when a
/// back face lit from behind does.
fn needed_vertices(mesh: &RasterMesh<'_>, vis: &Visibility, two_sided: bool) -> Vec<AtomicU8> {
    let need: Vec<AtomicU8> = bytemuck::zeroed_vec(mesh.positions.len());
    vis.ids.par_chunks(1 << 14).for_each(|ids| {
        let mut last = EMPTY;
        for &id in ids {
            // Neighbouring samples mostly see the same triangle.
            if id == EMPTY || id == last {
                continue;
            }
            last = id;
            let t = (id & ID_MASK) as usize;
            let bit = if two_sided && id & BACK != 0 { 2 } else { 1 };
            for &v in &mesh.indices[3 * t..3 * t + 3] {
                let flag = &need[v as usize];
                if flag.load(Ordering::Relaxed) & bit == 0 {
                    flag.fetch_or(bit, Ordering::Relaxed);
                }
            }
        }
    });
    need
}

/// Gouraud: the equation at the vertices that `need` marks with `bit` (their
/// world point and normal; for the back side, the normal turned towards the
/// eye by [`towards_eye`]), in batches: the same values as
/// [`Context::light`] there. Other vertices are left at zero.
fn lit_vertices(
    mesh: &RasterMesh<'_>,
    settings: &RenderSettings,
    colors: Option<&[[u8; 4]]>,
    shader: &BatchShader,
    need: &[AtomicU8],
    bit: u8,
    back_side: bool,
) -> Vec<Vec3> {
    const PER: usize = 1 << 14;
    let normal_matrix = settings.normal_matrix();
    let normals = mesh.normals.unwrap_or_default();
    let backward = settings.camera.backward();
    let mut out = vec![Vec3::ZERO; mesh.positions.len()];
    out.par_chunks_mut(PER).enumerate().for_each_init(
        || (Box::new(Batch::default()), [0u32; BATCH]),
        |(batch, slots), (k, out)| {
            let first = k * PER;
            batch.len = 0;
            for v in first..first + out.len() {
                if need[v].load(Ordering::Relaxed) & bit == 0 {
                    continue;
                }
                let [p, mut n] =
                    world_vertex(settings, normal_matrix, mesh.positions[v], normals[v]);
                if back_side {
                    n = towards_eye(&settings.camera, backward, p, n);
                }
                let c = colors.map_or(Vec3::ZERO, |cs| unit_color(cs[v]));
                slots[batch.len] = v as u32;
                batch.push(p, n, c);
                if batch.len == BATCH {
                    flush(shader, batch, slots, out, first);
                }
            }
            if batch.len > 0 {
                flush(shader, batch, slots, out, first);
            }
        },
    );
    out
}

/// How many triangle setups each thread keeps, by id: the rows a thread
/// shades follow each other, and a small triangle that one row meets is met
/// again by the next (at 871K triangles on 1080p, nearly every pixel sees a
/// different triangle, so the setup would otherwise run once per pixel).
const SETUPS: usize = 1024;

/// Shades every sample, averages each pixel's samples, applies gamma and
/// rounds to 8 bits.
/// The batch shader of a frame's lights, material, specular model and camera.
pub(crate) fn batch_shader(settings: &RenderSettings, use_colors: bool) -> BatchShader {
    BatchShader::new(
        &settings.lights,
        &settings.material,
        settings.specular,
        &settings.camera,
        use_colors,
    )
}

pub(crate) fn resolve(
    mesh: &RasterMesh<'_>,
    settings: &RenderSettings,
    vis: &Visibility,
    maps: &[Option<ShadowMap>],
) -> Image {
    let (w, h, s) = (settings.width, settings.height, settings.samples);
    let normal_matrix = settings.normal_matrix();
    let use_colors = settings.vertex_colors && mesh.colors.is_some();
    let shader = batch_shader(settings, use_colors);
    let ground_shader = settings.ground.map(|g| {
        BatchShader::new(
            &settings.lights,
            &g.material,
            settings.specular,
            &settings.camera,
            false,
        )
    });
    let lit = if settings.shading == ShadingMode::Gouraud {
        // Only the vertices of visible triangles, on the sides they are seen.
        let colors = mesh.colors.filter(|_| use_colors);
        let need = needed_vertices(mesh, vis, settings.two_sided);
        let side = |bit, back| lit_vertices(mesh, settings, colors, &shader, &need, bit, back);
        let back = if settings.two_sided {
            side(2, true)
        } else {
            Vec::new()
        };
        [side(1, false), back]
    } else {
        [Vec::new(), Vec::new()]
    };
    let ctx = Context {
        mesh,
        settings,
        vis,
        normal_matrix,
        use_colors,
        back: settings.camera.backward(),
        lit,
        maps,
        split: !maps.is_empty() && settings.shading != ShadingMode::Phong,
        texture: mesh.texture.filter(|t| {
            settings.textures && !t.set.textures.is_empty() && t.uvs.len() == mesh.positions.len()
        }),
        ndc_per_sample: [2.0 / f64::from(vis.width), 2.0 / f64::from(vis.height)],
    };
    // Phong on a textured triangle: the texel is the sample's colour.
    let texture_shader = ctx.texture.map(|_| {
        let sh = batch_shader(settings, true);
        if settings.texture_ambient {
            sh
        } else {
            sh.keeping_ambient()
        }
    });
    let phong = settings.shading == ShadingMode::Phong;
    let inv_gamma = settings.inverse_gamma();
    let scale = 1.0 / (s * s) as f32;
    let sh = f64::from(vis.height);
    let sw = vis.width as usize;
    // NDC x of sample column xs is (xs + 0.5) * dx - 1.
    let dx = 2.0 / f64::from(vis.width);
    // A batch of Phong samples: each light's visibility at them, then the
    // equation.
    let shade_batch =
        |sh: &BatchShader, batch: &mut Batch, slots: &[u32; BATCH], samples: &mut [Vec3]| {
            fill_visible_batch(maps, batch);
            flush(sh, batch, slots, samples, 0);
        };
    let mut rgba = vec![0u8; w as usize * h as usize * 4];
    rgba.par_chunks_mut(w as usize * 4)
        .enumerate()
        .for_each_init(
            || {
                // No triangle's id is EMPTY: every slot starts unset.
                let cache: Vec<Tri> = (0..SETUPS).map(|_| Tri::unset()).collect();
                let acc = vec![Vec3::ZERO; w as usize];
                let samples = vec![Vec3::ZERO; sw];
                (
                    acc,
                    samples,
                    cache,
                    [
                        Box::new(Batch::default()),
                        Box::new(Batch::default()),
                        Box::new(Batch::default()),
                    ],
                    [[0u32; BATCH]; 3],
                )
            },
            |(acc, samples, cache, batches, slot_pair), (y, row)| {
                acc.fill(Vec3::ZERO);
                for sy in 0..s {
                    let ys = y as u32 * s + sy;
                    let py = 1.0 - (f64::from(ys) + 0.5) / sh * 2.0;
                    let ids = &vis.ids[ys as usize * sw..][..sw];
                    // Phong samples wait in the batch (the ground's in a
                    // second one) and are shaded eight at a time; the others
                    // are shaded on the spot.
                    for b in batches.iter_mut() {
                        b.len = 0;
                    }
                    for (xs, &id) in ids.iter().enumerate() {
                        if id == EMPTY {
                            samples[xs] = settings.background;
                            continue;
                        }
                        let t = &mut cache[id as usize % SETUPS];
                        if t.id != id {
                            ctx.setup_into(id, t);
                        }
                        let t = &*t;
                        let px = (xs as f64 + 0.5) * dx - 1.0;
                        if phong {
                            let (p, mut n, mut c) = Context::surface(t, px, py);
                            if t.back {
                                n = towards_eye(&settings.camera, ctx.back, p, n);
                            }
                            let (k, sh) = match (&ground_shader, t.texture, &texture_shader) {
                                (Some(g), _, _) if t.ground => (1, g),
                                (_, Some(tk), Some(ts)) => {
                                    c = ctx.texel(t, tk, px, py);
                                    (2, ts)
                                }
                                _ => (0, &shader),
                            };
                            let (batch, slots) = (&mut batches[k], &mut slot_pair[k]);
                            slots[batch.len] = xs as u32;
                            batch.push(p, n, c);
                            if batch.len == BATCH {
                                shade_batch(sh, batch, slots, samples);
                            }
                        } else {
                            samples[xs] = ctx.eval(t, px, py);
                        }
                    }
                    if batches[0].len > 0 {
                        shade_batch(&shader, &mut batches[0], &slot_pair[0], samples);
                    }
                    if let Some(g) = &ground_shader
                        && batches[1].len > 0
                    {
                        shade_batch(g, &mut batches[1], &slot_pair[1], samples);
                    }
                    if let Some(ts) = &texture_shader
                        && batches[2].len > 0
                    {
                        shade_batch(ts, &mut batches[2], &slot_pair[2], samples);
                    }
                    // Each pixel's samples lie side by side in the row; they
                    // are summed in order.
                    for (a, v) in acc.iter_mut().zip(samples.chunks_exact(s as usize)) {
                        for &v in v {
                            *a += v;
                        }
                    }
                }
                encode_row(acc, scale, inv_gamma, row);
            },
        );
    Image {
        width: w,
        height: h,
        rgba,
    }
}
