//! A multi-core CPU rasterizer that draws a lit triangle mesh into an image.
//!
//! The pipeline, each stage spread over all cores with rayon:
//!
//! 1. **Vertices**: every vertex is taken to clip space once.
//! 2. **Setup and binning**: each triangle is culled (optionally), clipped in
//!    homogeneous space when it crosses the near plane or leaves a wide guard
//!    band, snapped to a fixed-point grid (1/256 pixel) and put in the bins of
//!    the bands of rows it covers. A triangle that covers no pixel centre is
//!    dropped here, which is most triangles of a dense scan.
//! 3. **Visibility**: each band of rows is rasterized by one thread, triangle
//!    after triangle in mesh order: edge functions with the top-left fill rule
//!    and a depth buffer (strictly nearer wins, so ties keep the first triangle).
//!    Each pixel keeps the triangle it sees.
//! 4. **Shading**: each visible sample is shaded once with perspective-correct
//!    barycentrics (homogeneous 2D, exact even for clipped triangles), in the
//!    chosen mode: `flat` (the face's own normal), `gouraud` (the equation at the
//!    vertices, colours interpolated) or `phong` (normals interpolated, the
//!    equation per pixel). The equation is [`meshlight_shading::light_terms`],
//!    evaluated eight points at a time by [`meshlight_shading::BatchShader`].
//!    Small triangles are rasterized four samples at a time.
//! 5. **Resolve**: supersamples are averaged, gamma applied and values rounded
//!    to 8 bits ([`encode_row`]).
//!
//! The output depends only on the inputs: bands, bins and chunk sizes are fixed,
//! so any thread count gives the same bytes.

pub mod edl;
mod points;
mod raster;
mod shade;
mod shadow;

use glam::{Mat4, Vec3};
use meshlight_shading::{Camera, Light, Material, SpecularModel};

pub use edl::{EDL_SCALE, Edl};
pub use points::{PointSize, RasterPoints, render_points};
pub use raster::{SUBPIXEL_BITS, Stats, Visibility, depth_map, visibility};
pub use shadow::{
    ShadowFrame, ShadowMap, ShadowSource, ShadowTexel, Shadows, bias_texels, build_maps,
};

/// How surfaces are shaded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ShadingMode {
    /// One normal per face (the polygon's own); one colour per face.
    Flat,
    /// The equation at each vertex, the colours interpolated.
    Gouraud,
    /// The normal interpolated and the equation at each pixel.
    #[default]
    Phong,
}

/// What a mesh gives the rasterizer. Positions, normals and flat data are in
/// object space; [`RenderSettings::model`] takes them to world space.
#[derive(Debug, Clone, Copy)]
pub struct RasterMesh<'a> {
    /// Vertex positions.
    pub positions: &'a [Vec3],
    /// Three vertex indices per triangle, counter-clockwise seen from the front.
    pub indices: &'a [u32],
    /// Unit vertex normals (needed by Gouraud and Phong shading).
    pub normals: Option<&'a [Vec3]>,
    /// Vertex colours (RGBA bytes; `value / 255` replaces ρ_a and ρ_d).
    pub colors: Option<&'a [[u8; 4]]>,
    /// A unit normal per triangle for flat shading (its polygon's); without
    /// it, each triangle's own.
    pub flat_normals: Option<&'a [Vec3]>,
    /// The point per triangle where flat shading evaluates the equation (its
    /// polygon's centroid); without it, each triangle's centroid.
    pub flat_points: Option<&'a [Vec3]>,
    /// Texture coordinates per vertex and the textures they index: a
    /// textured triangle's texel replaces ρ_d (and ρ_a, see
    /// [`RenderSettings::texture_ambient`]).
    pub texture: Option<MeshTexture<'a>>,
}

/// A mesh's texture coordinates and textures.
#[derive(Debug, Clone, Copy)]
pub struct MeshTexture<'a> {
    /// One `(u, v)` per vertex.
    pub uvs: &'a [glam::Vec2],
    /// The textures, and which triangle uses which.
    pub set: &'a meshlight_shading::TextureSet,
}

/// Everything about one image except the mesh.
#[derive(Debug, Clone)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Object → world transform (for example the fit to the unit view volume).
    pub model: Mat4,
    /// The camera, in world space.
    pub camera: Camera,
    /// Lights, already in world space (see [`Light::to_world`]).
    pub lights: Vec<Light>,
    /// The surface.
    pub material: Material,
    /// Whether vertex colours replace ρ_a and ρ_d (when the mesh has them).
    pub vertex_colors: bool,
    /// Whether a textured triangle's texel replaces ρ_d (when the mesh has
    /// textures); it takes the place of the vertex colour there.
    pub textures: bool,
    /// Whether the texel replaces ρ_a too (else ρ_a stays the material's).
    pub texture_ambient: bool,
    /// Flat, Gouraud or Phong.
    pub shading: ShadingMode,
    /// Phong or Blinn-Phong highlights.
    pub specular: SpecularModel,
    /// Linear RGB of pixels that no triangle covers.
    pub background: Vec3,
    /// Light back faces with the flipped normal.
    pub two_sided: bool,
    /// Skip faces that face away from the camera.
    pub cull: bool,
    /// Supersampling factor per axis (1 = none).
    pub samples: u32,
    /// Output gamma: each channel is written as `c^(1/gamma)`; 1 keeps the
    /// equation's linear values.
    pub gamma: f32,
    /// Shadows (an extension of the lecture's local model): which lights
    /// cast them and how; `None`: none.
    pub shadows: Option<Shadows>,
    /// The triangles from `first_triangle` on (a ground plane) lit with
    /// their own material, vertex colours aside; `None`: one material.
    pub ground: Option<Ground>,
    /// Eye-dome lighting of point clouds (see the `edl` module); `None`:
    /// off. Meshes ignore it.
    pub edl: Option<Edl>,
}

/// A part of the mesh with a material of its own (the ground plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Its first triangle; it runs to the end of the mesh.
    pub first_triangle: usize,
    /// Its material.
    pub material: Material,
}

/// An 8-bit RGBA image, rows from the top, pixel (0, 0) at the top left.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: Vec<u8>,
}

impl Image {
    /// The RGBA bytes of pixel (x, y).
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = 4 * (y as usize * self.width as usize + x as usize);
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }
}

/// Why a render could not run.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum RenderError {
    /// Width, height or samples is zero, or the sample grid is too large.
    Size(String),
    /// An index points past the vertices, or an attribute has the wrong length.
    Mesh(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::Size(s) => write!(f, "image size: {s}"),
            RenderError::Mesh(s) => write!(f, "mesh: {s}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// One output pixel from the sum of its samples' linear colours: averaged
/// (`scale` is one over the sample count), clamped, gamma applied, and each
/// channel rounded half up to 8 bits; alpha is opaque. Both the CPU rasterizer
/// and the GPU path resolve through this, so they round alike.
#[inline]
#[must_use]
pub fn encode_pixel(sum: Vec3, scale: f32, inv_gamma: f32) -> [u8; 4] {
    let c = (sum * scale).clamp(Vec3::ZERO, Vec3::ONE);
    let c = if inv_gamma == 1.0 {
        c
    } else {
        apply_gamma(c, inv_gamma)
    };
    let q = |v: f32| (v * 255.0 + 0.5) as u8;
    [q(c.x), q(c.y), q(c.z), 255]
}

/// [`encode_pixel`] for a row of pixels: `sums[i]` into `rgba[4 i..4 i + 4]`.
/// The same bytes; without gamma, eight channels at a time (SIMD lanes).
pub fn encode_row(sums: &[Vec3], scale: f32, inv_gamma: f32, rgba: &mut [u8]) {
    let n = sums.len().min(rgba.len() / 4);
    let (sums, rgba) = (&sums[..n], &mut rgba[..4 * n]);
    // Eight pixels: 24 channels, three vectors.
    let whole = if inv_gamma == 1.0 { n / 8 * 8 } else { 0 };
    let flat: &[f32] = bytemuck::cast_slice(&sums[..whole]);
    let (lo, hi, k) = (
        wide::f32x8::ZERO,
        wide::f32x8::ONE,
        wide::f32x8::splat(scale),
    );
    for (c, px) in flat.chunks_exact(24).zip(rgba.chunks_exact_mut(32)) {
        let mut bytes = [0u8; 24];
        for (v, b) in c.chunks_exact(8).zip(bytes.chunks_exact_mut(8)) {
            let v = wide::f32x8::from(<[f32; 8]>::try_from(v).unwrap_or_default());
            // clamp as glam does (max, then min), then round half up: the
            // values are in [0.5, 255.5], so truncating is `as u8`.
            let q = (v * k).fast_max(lo).fast_min(hi) * wide::f32x8::splat(255.0)
                + wide::f32x8::splat(0.5);
            for (b, q) in b.iter_mut().zip(q.fast_trunc_int().to_array()) {
                *b = q as u8;
            }
        }
        for (p, c) in px.chunks_exact_mut(4).zip(bytes.chunks_exact(3)) {
            p.copy_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    for (s, px) in sums[whole..]
        .iter()
        .zip(rgba[4 * whole..].chunks_exact_mut(4))
    {
        px.copy_from_slice(&encode_pixel(*s, scale, inv_gamma));
    }
}

/// `c^inv_gamma` per channel. Not inlined on purpose: LLVM may evaluate an
/// inlined `powf` (a pure intrinsic) on both sides of the `inv_gamma == 1`
/// test and select the result, which put three `powf` calls on every pixel of
/// a linear image (a third of a render's time).
#[inline(never)]
fn apply_gamma(c: Vec3, inv_gamma: f32) -> Vec3 {
    c.powf(inv_gamma)
}

/// The largest sample grid side (keeps fixed-point coordinates in range).
pub const MAX_SAMPLE_SIDE: u32 = 16384;

impl RenderSettings {
    /// Settings for a `width` x `height` image through `camera` with
    /// everything else plain, for a caller to change what it needs: the
    /// identity model, no lights, the default material, vertex colours on,
    /// Phong shading with the Phong specular model, a black background,
    /// two-sided lighting, no culling, one sample, gamma 1, no shadows and
    /// no ground.
    ///
    /// ```
    /// use meshlight_raster::RenderSettings;
    /// use meshlight_shading::{Camera, Projection};
    /// let camera = Camera::framing(glam::Vec3::ZERO, 1.0, Projection::Orthographic { height: 2.0 }, 0.0, 0.0, 1.0);
    /// let s = RenderSettings { gamma: 2.2, ..RenderSettings::plain(64, 64, camera) };
    /// assert!(s.lights.is_empty() && s.samples == 1);
    /// ```
    #[must_use]
    pub fn plain(width: u32, height: u32, camera: Camera) -> RenderSettings {
        RenderSettings {
            width,
            height,
            model: Mat4::IDENTITY,
            camera,
            lights: Vec::new(),
            material: Material::default(),
            vertex_colors: true,
            textures: true,
            texture_ambient: true,
            shading: ShadingMode::Phong,
            specular: SpecularModel::Phong,
            background: Vec3::ZERO,
            two_sided: true,
            cull: false,
            samples: 1,
            gamma: 1.0,
            shadows: None,
            ground: None,
            edl: None,
        }
    }

    /// The matrix that takes object-space normals to world space: the inverse
    /// transpose of the model's linear part (identity when that is singular).
    #[must_use]
    pub fn normal_matrix(&self) -> glam::Mat3 {
        let m = glam::Mat3::from_mat4(self.model);
        if m.determinant().abs() > f32::MIN_POSITIVE {
            m.inverse().transpose()
        } else {
            glam::Mat3::IDENTITY
        }
    }

    /// `1 / gamma`, or 1 for a gamma that is not a positive number.
    #[must_use]
    pub fn inverse_gamma(&self) -> f32 {
        if self.gamma > 0.0 && self.gamma.is_finite() {
            1.0 / self.gamma
        } else {
            1.0
        }
    }

    fn check(&self, mesh: &RasterMesh<'_>) -> Result<(), RenderError> {
        self.check_size()?;
        self.check_mesh(mesh)
    }

    pub(crate) fn check_size(&self) -> Result<(), RenderError> {
        if self.width == 0 || self.height == 0 || self.samples == 0 {
            return Err(RenderError::Size(format!(
                "{}x{} with {} samples per axis: all must be at least 1",
                self.width, self.height, self.samples
            )));
        }
        let (sw, sh) = (
            u64::from(self.width) * u64::from(self.samples),
            u64::from(self.height) * u64::from(self.samples),
        );
        if sw > u64::from(MAX_SAMPLE_SIDE) || sh > u64::from(MAX_SAMPLE_SIDE) {
            return Err(RenderError::Size(format!(
                "{sw}x{sh} samples: at most {MAX_SAMPLE_SIDE} per side"
            )));
        }
        Ok(())
    }

    fn check_mesh(&self, mesh: &RasterMesh<'_>) -> Result<(), RenderError> {
        let n = mesh.positions.len();
        if !mesh.indices.len().is_multiple_of(3) {
            return Err(RenderError::Mesh(format!(
                "{} indices is not a whole number of triangles",
                mesh.indices.len()
            )));
        }
        if mesh.indices.len() / 3 > raster::ID_MASK as usize {
            return Err(RenderError::Mesh("too many triangles".into()));
        }
        if let Some(&bad) = mesh.indices.iter().find(|&&i| i as usize >= n) {
            return Err(RenderError::Mesh(format!(
                "index {bad} with only {n} vertices"
            )));
        }
        let tris = mesh.indices.len() / 3;
        let lens = [
            ("normals", mesh.normals.map(<[_]>::len), n),
            ("colors", mesh.colors.map(<[_]>::len), n),
            ("flat normals", mesh.flat_normals.map(<[_]>::len), tris),
            ("flat points", mesh.flat_points.map(<[_]>::len), tris),
        ];
        for (what, len, want) in lens {
            if let Some(len) = len
                && len != want
            {
                return Err(RenderError::Mesh(format!("{len} {what}, expected {want}")));
            }
        }
        if self.shading != ShadingMode::Flat && mesh.normals.is_none() {
            return Err(RenderError::Mesh(
                "Gouraud and Phong shading need vertex normals".into(),
            ));
        }
        Ok(())
    }
}

/// Renders the mesh. The result is the same for any thread count.
///
/// # Errors
/// [`RenderError`] for an empty or oversized image, or a mesh whose indices or
/// attribute lengths do not fit together.
pub fn render(mesh: &RasterMesh<'_>, settings: &RenderSettings) -> Result<Image, RenderError> {
    Ok(render_with_stats(mesh, settings)?.0)
}

/// [`render`], and where its time went.
///
/// # Errors
/// As [`render`].
pub fn render_with_stats(
    mesh: &RasterMesh<'_>,
    settings: &RenderSettings,
) -> Result<(Image, Stats), RenderError> {
    settings.check(mesh)?;
    let s = settings.samples;
    let (sw, sh) = (settings.width * s, settings.height * s);
    let mvp = settings.camera.view_projection(sw as f32 / sh as f32) * settings.model;
    let visibility = |screen: &mut raster::Screen| {
        raster::visibility_into(
            mesh.positions,
            mesh.indices,
            mvp,
            sw,
            sh,
            settings.cull,
            screen,
        )
    };
    let shadow_maps = |screen: &mut raster::Screen| {
        let t = web_time::Instant::now();
        let maps = match &settings.shadows {
            Some(sh) if sh.casting.iter().any(|&c| c) => shadow::build_maps_into(
                mesh.positions,
                mesh.indices,
                settings.model,
                &settings.lights,
                sh,
                screen,
            ),
            _ => Vec::new(),
        };
        let ms = if maps.is_empty() {
            0.0
        } else {
            t.elapsed().as_secs_f64() * 1000.0
        };
        (maps, ms)
    };
    // Orthographic and spot maps need nothing from the camera's pass: drawn
    // beside it, each fills the cores the other leaves idle (its tails, its
    // serial steps), with a vertex buffer of its own (the peak memory of a
    // 7.2M render is elsewhere). A point light's cube faces are drawn after
    // it, into the same vertex buffer: beside it, up to six maps written
    // all over and the camera's bins slowed each other (7.2M, render_ms
    // per-round ratio to the unshadowed render 1.33 -> 1.44, peak RSS 342
    // -> 365 MiB).
    let cube = settings.shadows.as_ref().is_some_and(|sh| {
        settings
            .lights
            .iter()
            .zip(&sh.casting)
            .any(|(l, &c)| c && matches!(l.kind, meshlight_shading::LightKind::Point { .. }))
    });
    let (vis, (maps, shadow_ms)) = if cube {
        let mut screen = Vec::new();
        let vis = visibility(&mut screen);
        (vis, shadow_maps(&mut screen))
    } else {
        rayon::join(
            || visibility(&mut Vec::new()),
            || shadow_maps(&mut Vec::new()),
        )
    };
    let t = web_time::Instant::now();
    let image = shade::resolve(mesh, settings, &vis, &maps);
    drop(maps);
    let stats = Stats {
        shade_ms: t.elapsed().as_secs_f64() * 1000.0,
        shadow_ms,
        ..vis.stats
    };
    Ok((image, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_row_gives_encode_pixel_bytes() {
        // Every 8-bit boundary and its neighbours, out-of-range values, NaN
        // and infinities, in rows that are not a whole number of lanes.
        let mut values: Vec<f32> = (0..=255)
            .flat_map(|i| {
                let v = (i as f32 + 0.5) / 255.0;
                [
                    v,
                    f32::from_bits(v.to_bits() - 1),
                    f32::from_bits(v.to_bits() + 1),
                ]
            })
            .collect();
        values.extend([
            -1.0,
            -0.0,
            0.0,
            1.0,
            2.0,
            f32::NAN,
            f32::INFINITY,
            -f32::INFINITY,
        ]);
        let sums: Vec<Vec3> = values
            .iter()
            .enumerate()
            .map(|(i, &v)| Vec3::new(v, values[(i * 7 + 3) % values.len()], 1.0 - v))
            .collect();
        for (scale, inv_gamma) in [(1.0, 1.0), (0.25, 1.0), (1.0, 1.0 / 2.2)] {
            for len in [sums.len(), 17, 8, 3] {
                let mut row = vec![0u8; 4 * len];
                encode_row(&sums[..len], scale, inv_gamma, &mut row);
                for (i, s) in sums[..len].iter().enumerate() {
                    assert_eq!(
                        row[4 * i..4 * i + 4],
                        encode_pixel(*s, scale, inv_gamma),
                        "pixel {i} {s:?} scale {scale} gamma {inv_gamma}"
                    );
                }
            }
        }
    }
}
