//! The wgpu pipeline: the shading crate's equations in WGSL (`shading.wgsl`,
//! each function naming the Rust one it mirrors), drawn from static vertex and
//! index buffers with 32-bit indices.
//!
//! [`GpuRenderer::new`] opens a headless device (any backend wgpu finds: a
//! real GPU, or Mesa's lavapipe / llvmpipe on a machine without one);
//! [`GpuMesh::upload`] copies a mesh to it once; [`GpuRenderer::render`] draws
//! it offscreen with the same [`RenderSettings`] the CPU rasterizer takes and
//! returns the same kind of [`Image`].

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use meshlight_raster::{Image, PointSize, RasterMesh, RenderSettings, ShadingMode, encode_pixel};
use meshlight_shading::{LightKind, Projection, SpecularModel};
use rayon::prelude::*;
use wgpu::util::DeviceExt;

mod edl;
mod overlay;
mod provoking;
mod shadow;
mod splat;
mod texture;

use overlay::OverlayPipelines;
pub use overlay::{LineVertex, Lines, Overlay, Wireframe};
pub use splat::{
    GpuSplats, SPLAT_FORMAT, SplatComposite, SplatPipeline, splats_supported, write_splat_image,
};

/// The most lights the shaders take.
pub const MAX_LIGHTS: usize = 16;

/// What can go wrong on the GPU side.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum GpuError {
    /// No adapter or device could be opened.
    NoDevice(String),
    /// The scene or mesh does not fit the pipeline.
    Unsupported(String),
    /// Reading the image back failed.
    Readback(String),
}

impl std::fmt::Display for GpuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GpuError::NoDevice(s) => write!(f, "no GPU device: {s}"),
            GpuError::Unsupported(s) => write!(f, "not supported on the GPU path: {s}"),
            GpuError::Readback(s) => write!(f, "reading the image back: {s}"),
        }
    }
}

impl std::error::Error for GpuError {}

/// Where an offscreen frame's time went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GpuStats {
    /// Submitting the draw and waiting for it: the frame time a window would see.
    pub draw_ms: f64,
    /// Copying the image to a buffer and mapping it.
    pub readback_ms: f64,
    /// Averaging supersamples, gamma and rounding on the CPU.
    pub resolve_ms: f64,
}

/// A flat-shading vertex as the shaders see it (`FlatIn`; 40 bytes): its
/// position, and, for the triangle it is first in, that triangle's normal,
/// mean colour and point (see `provoking.rs`).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    color: [u8; 4],
    flat_point: [f32; 3],
}

/// An indexed vertex for Gouraud and Phong shading (`VIn`; 28 bytes: a
/// software rasterizer fetches every byte of every vertex).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct SmoothVertex {
    position: [f32; 3],
    normal: [f32; 3],
    color: [u8; 4],
}

/// One light as the shaders see it (`Light` in shading.wgsl; 112 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuLight {
    kind: [u32; 4],
    position: [f32; 4],
    direction: [f32; 4],
    intensity: [f32; 4],
    ambient: [f32; 4],
    attenuation: [f32; 4],
    spot: [f32; 4],
}

/// The uniform block (`Globals` in shading.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Globals {
    mvp: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    normal_matrix: [[f32; 4]; 4],
    eye: [f32; 4],
    back: [f32; 4],
    mat_ambient: [f32; 4],
    mat_diffuse: [f32; 4],
    mat_specular: [f32; 4],
    flags: [u32; 4],
    counts: [u32; 4],
    /// x: 1/gamma, y: 1 when the shader applies it.
    output: [f32; 4],
    /// Points: radius (pixels, or world units when y is 1), the projection's
    /// y scale times the model's scale, 1 when lit.
    points: [f32; 4],
    /// The viewport: x, y, width, height.
    viewport: [f32; 4],
    lights: [GpuLight; MAX_LIGHTS],
}

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// The offscreen colour target: linear f32, resolved on the CPU as the CPU
/// rasterizer resolves. OpenGL (llvmpipe, virgl, an old GPU, WebGL2) cannot
/// render to it, and gets [`GL_COLOR_FORMAT`].
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// The offscreen colour target on OpenGL: linear f16 (11 bits of mantissa,
/// 2^-11 steps below 1, far finer than the 1/255 the output keeps).
const GL_COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The offscreen colour format for a device on `backend`.
fn color_format(backend: wgpu::Backend) -> wgpu::TextureFormat {
    if backend == wgpu::Backend::Gl {
        GL_COLOR_FORMAT
    } else {
        COLOR_FORMAT
    }
}

/// A half-precision float's value (IEEE 754 binary16).
fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f32::from(h & 0x3ff);
    sign * match exp {
        0 => frac * (2.0f32).powi(-24),
        31 if frac == 0.0 => f32::INFINITY,
        31 => f32::NAN,
        e => (1.0 + frac / 1024.0) * (2.0f32).powi(e - 15),
    }
}
/// A 2-D texture of `size` pixels, one sample, one mip level: the targets
/// of every pass (colour, depth, splats).
#[must_use]
pub fn target_texture(
    device: &wgpu::Device,
    label: &str,
    size: (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// An opaque colour to clear a target to.
#[must_use]
pub fn clear_color(c: Vec3) -> wgpu::Color {
    wgpu::Color {
        r: f64::from(c.x),
        g: f64::from(c.y),
        b: f64::from(c.z),
        a: 1.0,
    }
}

/// The depth format of every pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A headless wgpu device with the render pipelines.
pub struct GpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    /// The offscreen colour target's format ([`color_format`]).
    format: wgpu::TextureFormat,
    pipelines: Pipelines,
    /// The splat pipeline, made on first use.
    splat: std::sync::OnceLock<SplatPipeline>,
}

/// The render pipelines for one colour format: what a window and the
/// offscreen renderer share.
pub struct Pipelines {
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    format: wgpu::TextureFormat,
    /// Pipelines built so far, specialised for a scene's lights and specular
    /// model (see `shader_source`), by mode and culling.
    cache: std::sync::Mutex<std::collections::HashMap<PipelineKey, wgpu::RenderPipeline>>,
    /// Whether the shader applies the output gamma (a window) or leaves it to
    /// the CPU resolve (offscreen, so supersamples average linear values).
    gamma_in_shader: bool,
    overlay: OverlayPipelines,
    shadows: shadow::ShadowPipelines,
    edl: edl::EdlPipelines,
    textures: texture::TextureBinding,
}

/// What a mesh pipeline is specialised for.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct PipelineKey {
    /// Each light's kind, in order: 0 point, 1 directional, 2 spot.
    kinds: Vec<u8>,
    blinn_phong: bool,
    two_sided: bool,
    vertex_colors: bool,
    orthographic: bool,
    shader_gamma: bool,
    /// 0 flat, 1 Gouraud, 2 Phong.
    mode: u8,
    cull: bool,
    /// Per light: whether it has a shadow map this frame.
    shadowed: Vec<bool>,
    /// Points drawn for eye-dome lighting (into its linear float target).
    edl: bool,
    /// Triangles with a texture (the `_tex` entry points, uvs in a second
    /// vertex buffer).
    textured: bool,
    /// The texel replaces ρ_a too.
    texture_ambient: bool,
}

impl PipelineKey {
    fn any_shadowed(&self) -> bool {
        self.shadowed.iter().any(|&b| b)
    }
}

/// shading.wgsl with the constants and the light sum for one scene: a
/// software rasterizer (lavapipe) runs every branch of a per-fragment switch
/// on the light kind, so each light's source function is named here instead.
fn shader_source(key: &PipelineKey) -> String {
    use std::fmt::Write;
    let mut src = String::from(include_str!("shading.wgsl"));
    let _ = writeln!(
        src,
        "\nconst BLINN_PHONG: bool = {};\nconst TWO_SIDED: bool = {};\nconst VERTEX_COLORS: bool = {};\nconst ORTHOGRAPHIC: bool = {};\nconst SHADER_GAMMA: bool = {};\nconst TEXTURE_AMBIENT: bool = {};\n",
        key.blinn_phong,
        key.two_sided,
        key.vertex_colors,
        key.orthographic,
        key.shader_gamma,
        key.texture_ambient
    );
    src.push_str(
        "fn sum_lights(p: vec3<f32>, m: vec3<f32>, v: vec3<f32>, mat: Material) -> vec3<f32> {\n    var sum = vec3<f32>(0.0);\n",
    );
    for (i, k) in key.kinds.iter().enumerate() {
        let f = source_fn(*k);
        let _ = writeln!(
            src,
            "    sum = sum + light_terms(g.lights[{i}], {f}(g.lights[{i}], p), m, v, mat);"
        );
    }
    src.push_str("    return sum;\n}\n");
    // The same sum with each shadowed light's direct terms scaled by its
    // visibility at q with normal nq.
    src.push_str(
        "fn sum_lights_seen(p: vec3<f32>, m: vec3<f32>, v: vec3<f32>, mat: Material, q: vec3<f32>, nq: vec3<f32>) -> vec3<f32> {\n    var sum = vec3<f32>(0.0);\n",
    );
    for (i, k) in key.kinds.iter().enumerate() {
        let f = source_fn(*k);
        if key.shadowed.get(i).copied().unwrap_or(false) {
            let _ = writeln!(
                src,
                "    {{ let t = light_parts(g.lights[{i}], {f}(g.lights[{i}], p), m, v, mat); sum = sum + t.ambient + shadow_visibility({i}u, q, nq) * t.direct; }}"
            );
        } else {
            let _ = writeln!(
                src,
                "    sum = sum + light_terms(g.lights[{i}], {f}(g.lights[{i}], p), m, v, mat);"
            );
        }
    }
    src.push_str("    return sum;\n}\n");
    // Textured: each light's split terms, with ρ_a = ρ_d = 1, the shadowed
    // ones' direct terms scaled by the visibility at q with normal nq.
    src.push_str(
        "fn sum_textured(p: vec3<f32>, m: vec3<f32>, v: vec3<f32>, q: vec3<f32>, nq: vec3<f32>) -> Textured {\n    var acc = Textured(vec3<f32>(0.0), vec3<f32>(0.0));\n    let mat = white();\n",
    );
    for (i, k) in key.kinds.iter().enumerate() {
        let f = source_fn(*k);
        let seen = if key.shadowed.get(i).copied().unwrap_or(false) {
            format!("shadow_visibility({i}u, q, nq)")
        } else {
            "1.0".to_owned()
        };
        let _ = writeln!(
            src,
            "    acc = add_split(acc, light_split(g.lights[{i}], {f}(g.lights[{i}], p), m, v, mat), {seen});"
        );
    }
    src.push_str("    return acc;\n}\n");
    if key.mode == 1 && key.textured {
        gouraud_textured(&mut src, key);
    } else if key.mode == 1 && key.any_shadowed() {
        gouraud_shadowed(&mut src, key);
    }
    src
}

/// The most shadowed lights textured Gouraud shading takes on a device
/// with `varyings` inter-stage variables: it interpolates the world point,
/// normal and uv, per side the two sums, and per side each shadowed light's
/// diffuse and specular terms.
fn gouraud_texture_shadow_limit(varyings: u32) -> usize {
    (varyings.saturating_sub(7) / 4) as usize
}

/// Textured Gouraud shading (the rasterizer's setup_textured and
/// eval_textured): each vertex keeps, per side, the terms the texel
/// multiplies and the rest, with each shadowed light's diffuse and specular
/// terms apart; the fragment samples the texel, scales the shadowed terms by
/// the light's visibility at its own point and normal, and sums.
fn gouraud_textured(src: &mut String, key: &PipelineKey) {
    use std::fmt::Write;
    let lit: Vec<usize> = (0..key.kinds.len())
        .filter(|&i| key.shadowed.get(i).copied().unwrap_or(false))
        .collect();
    src.push_str("struct GouraudTexOut {\n    @builtin(position) clip: vec4<f32>,\n    @location(0) world: vec3<f32>,\n    @location(1) normal: vec3<f32>,\n    @location(2) uv: vec2<f32>,\n    @location(3) lit_front: vec3<f32>,\n    @location(4) rest_front: vec3<f32>,\n    @location(5) lit_back: vec3<f32>,\n    @location(6) rest_back: vec3<f32>,\n");
    for j in 0..lit.len() {
        let at = 7 + 4 * j;
        let _ = writeln!(
            src,
            "    @location({}) df_{j}: vec3<f32>,\n    @location({}) sf_{j}: vec3<f32>,\n    @location({}) db_{j}: vec3<f32>,\n    @location({}) sb_{j}: vec3<f32>,",
            at,
            at + 1,
            at + 2,
            at + 3
        );
    }
    src.push_str("}\n\n@vertex\nfn vs_gouraud_tex(in: VInT) -> GouraudTexOut {\n    var out: GouraudTexOut;\n    out.clip = g.mvp * vec4<f32>(in.position, 1.0);\n    let world = (g.model * vec4<f32>(in.position, 1.0)).xyz;\n    out.world = world;\n    out.normal = (g.normal_matrix * vec4<f32>(in.normal, 0.0)).xyz;\n    out.uv = in.uv;\n    let n = world_normal(in.normal);\n    let v = view_vector(world);\n    let mat = white();\n    var nb = n;\n    if (TWO_SIDED) {\n        nb = towards_eye(n, v);\n    }\n    var front = Textured(vec3<f32>(0.0), vec3<f32>(0.0));\n    var back = Textured(vec3<f32>(0.0), vec3<f32>(0.0));\n");
    for (i, k) in key.kinds.iter().enumerate() {
        let f = source_fn(*k);
        let _ = writeln!(
            src,
            "    {{\n        let src = {f}(g.lights[{i}], world);\n        let tf = light_split(g.lights[{i}], src, n, v, mat);\n        let tb = light_split(g.lights[{i}], src, nb, v, mat);"
        );
        match lit.iter().position(|&l| l == i) {
            Some(j) => {
                let _ = writeln!(
                    src,
                    "        front = add_split(front, tf, 0.0);\n        back = add_split(back, tb, 0.0);\n        out.df_{j} = tf.diffuse;\n        out.sf_{j} = tf.specular;\n        out.db_{j} = tb.diffuse;\n        out.sb_{j} = tb.specular;"
                );
            }
            None => src.push_str(
                "        front = add_split(front, tf, 1.0);\n        back = add_split(back, tb, 1.0);\n",
            ),
        }
        src.push_str("    }\n");
    }
    src.push_str("    out.lit_front = front.lit;\n    out.rest_front = front.rest;\n    out.lit_back = back.lit;\n    out.rest_back = back.rest;\n    return out;\n}\n\n@fragment\nfn fs_gouraud_tex(in: GouraudTexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {\n    let c = texel(in.uv);\n    var n = unit(in.normal).xyz;\n    let back = TWO_SIDED && !front;\n    var lit = in.lit_front;\n    var rest = in.rest_front;\n    if (back) {\n        n = towards_eye(n, view_vector(in.world));\n        lit = in.lit_back;\n        rest = in.rest_back;\n    }\n");
    for (j, &i) in lit.iter().enumerate() {
        let _ = writeln!(
            src,
            "    {{\n        let seen = shadow_visibility({i}u, in.world, n);\n        if (back) {{\n            lit = lit + seen * in.db_{j};\n            rest = rest + seen * in.sb_{j};\n        }} else {{\n            lit = lit + seen * in.df_{j};\n            rest = rest + seen * in.sf_{j};\n        }}\n    }}"
        );
    }
    src.push_str("    return output(clamp(c * lit + rest, vec3<f32>(0.0), vec3<f32>(1.0)));\n}\n");
}

/// The WGSL function name of a light kind's source vector.
fn source_fn(kind: u8) -> &'static str {
    match kind {
        0 => "source_point",
        1 => "source_directional",
        _ => "source_spot",
    }
}

/// The most shadowed lights Gouraud shading takes on a device with
/// `varyings` inter-stage variables: it interpolates the world point and
/// normal, and per side the ambient sum and each shadowed light's direct
/// terms.
fn gouraud_shadow_limit(varyings: u32) -> usize {
    (varyings.saturating_sub(4) / 2) as usize
}

/// Gouraud with shadows (the rasterizer's eval_split): each vertex keeps,
/// per side, the ambient terms plus the unshadowed lights' direct ones, and
/// each shadowed light's direct terms apart; the fragment scales those by the
/// light's visibility at its own point and interpolated normal.
fn gouraud_shadowed(src: &mut String, key: &PipelineKey) {
    use std::fmt::Write;
    let lit: Vec<usize> = (0..key.kinds.len())
        .filter(|&i| key.shadowed.get(i).copied().unwrap_or(false))
        .collect();
    src.push_str("struct GouraudShadowOut {\n    @builtin(position) clip: vec4<f32>,\n    @location(0) world: vec3<f32>,\n    @location(1) normal: vec3<f32>,\n    @location(2) base_front: vec3<f32>,\n    @location(3) base_back: vec3<f32>,\n");
    for j in 0..lit.len() {
        let _ = writeln!(
            src,
            "    @location({}) front_{j}: vec3<f32>,\n    @location({}) back_{j}: vec3<f32>,",
            4 + 2 * j,
            5 + 2 * j
        );
    }
    src.push_str("}\n\n@vertex\nfn vs_gouraud_shadowed(in: VIn) -> GouraudShadowOut {\n    var out: GouraudShadowOut;\n    out.clip = g.mvp * vec4<f32>(in.position, 1.0);\n    let world = (g.model * vec4<f32>(in.position, 1.0)).xyz;\n    out.world = world;\n    out.normal = (g.normal_matrix * vec4<f32>(in.normal, 0.0)).xyz;\n    let n = world_normal(in.normal);\n    let v = view_vector(world);\n    let mat = material(in.color.rgb);\n    var nb = n;\n    if (TWO_SIDED) {\n        nb = towards_eye(n, v);\n    }\n    out.base_front = vec3<f32>(0.0);\n    out.base_back = vec3<f32>(0.0);\n");
    for (i, k) in key.kinds.iter().enumerate() {
        let f = source_fn(*k);
        let _ = writeln!(
            src,
            "    {{\n        let src = {f}(g.lights[{i}], world);\n        let tf = light_parts(g.lights[{i}], src, n, v, mat);\n        let tb = light_parts(g.lights[{i}], src, nb, v, mat);\n        out.base_front = out.base_front + tf.ambient;\n        out.base_back = out.base_back + tb.ambient;"
        );
        match lit.iter().position(|&l| l == i) {
            Some(j) => {
                let _ = writeln!(
                    src,
                    "        out.front_{j} = tf.direct;\n        out.back_{j} = tb.direct;"
                );
            }
            None => src.push_str(
                "        out.base_front = out.base_front + tf.direct;\n        out.base_back = out.base_back + tb.direct;\n",
            ),
        }
        src.push_str("    }\n");
    }
    src.push_str("    return out;\n}\n\n@fragment\nfn fs_gouraud_shadowed(in: GouraudShadowOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {\n    var n = unit(in.normal).xyz;\n    let back = TWO_SIDED && !front;\n    var sum = in.base_front;\n    if (back) {\n        n = towards_eye(n, view_vector(in.world));\n        sum = in.base_back;\n    }\n");
    for (j, &i) in lit.iter().enumerate() {
        let _ = writeln!(
            src,
            "    {{\n        let seen = shadow_visibility({i}u, in.world, n);\n        if (back) {{\n            sum = sum + seen * in.back_{j};\n        }} else {{\n            sum = sum + seen * in.front_{j};\n        }}\n    }}"
        );
    }
    src.push_str("    return output(clamp(sum, vec3<f32>(0.0), vec3<f32>(1.0)));\n}\n");
}

/// wgpu itself, at the version these types come from.
pub use wgpu;

/// A mesh in GPU buffers, drawn with indexed triangles (32-bit indices) in
/// every mode. For Gouraud and Phong shading the vertices are the mesh's own
/// (28 bytes each). For flat shading every triangle's first vertex is a vertex
/// of its own that carries the triangle's normal, point and mean colour
/// (40 bytes; about one vertex per triangle on a closed mesh, where drawing
/// unindexed takes three).
pub struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    vertex_count: u32,
    flat: bool,
    colors: bool,
    /// A point cloud (drawn as instanced splats): whether it has normals.
    points: Option<bool>,
    /// Textured: a uv per vertex of `vertices`, the textures, and the runs
    /// of triangles (in upload order) drawn with each.
    textures: Option<MeshTextures>,
}

/// A mesh's textures on the device.
struct MeshTextures {
    uvs: wgpu::Buffer,
    views: Vec<wgpu::TextureView>,
    runs: Vec<texture::Run>,
}

/// A uniform buffer at `binding`, read by the `visibility` stages.
pub(crate) fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A bind group layout of one uniform buffer at binding 0 (the meshes'
/// globals, the overlays', a shadow face's matrix).
pub(crate) fn uniform_layout(
    device: &wgpu::Device,
    label: &str,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[uniform_entry(0, visibility)],
    })
}

impl Pipelines {
    /// Compiles the shaders and pipelines for colour targets of `format`.
    /// `gamma_in_shader` applies the output gamma in the fragment shader (for
    /// a window); otherwise the target receives linear values.
    #[must_use]
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        gamma_in_shader: bool,
    ) -> Pipelines {
        let layout = crate::uniform_layout(device, "globals", wgpu::ShaderStages::VERTEX_FRAGMENT);
        let shadows = shadow::ShadowPipelines::new(device);
        let textures = texture::TextureBinding::new(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("meshlight"),
            bind_group_layouts: &[Some(&layout), Some(&shadows.layout), Some(&textures.layout)],
            immediate_size: 0,
        });
        Pipelines {
            layout,
            pipeline_layout,
            format,
            cache: std::sync::Mutex::default(),
            gamma_in_shader,
            overlay: OverlayPipelines::new(device, format),
            shadows,
            // A window's target is 8-bit with the gamma applied in the
            // shader; eye-dome lighting darkens linear values first.
            edl: edl::EdlPipelines::new(
                device,
                if gamma_in_shader {
                    GL_COLOR_FORMAT
                } else {
                    format
                },
                format,
            ),
            textures,
        }
    }

    /// The pipeline for a key, built on first use.
    fn pipeline(&self, device: &wgpu::Device, key: &PipelineKey) -> wgpu::RenderPipeline {
        let mut cache = self
            .cache
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(p) = cache.get(key) {
            return p.clone();
        }
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shading.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shader_source(key).into()),
        });
        let flat_attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4, 3 => Float32x3
        ];
        let smooth_attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4
        ];
        let (stride, attributes) = if key.mode == 0 {
            (std::mem::size_of::<Vertex>(), &flat_attributes[..])
        } else {
            (std::mem::size_of::<SmoothVertex>(), &smooth_attributes[..])
        };
        let mode = ["flat", "gouraud", "phong", "points"][usize::from(key.mode.min(3))];
        let mode = if key.textured && key.mode < 3 {
            format!("{mode}_tex")
        } else if key.any_shadowed() && key.mode < 2 {
            format!("{mode}_shadowed")
        } else {
            mode.to_string()
        };
        // Textured: the uvs in a second buffer, after the vertex's own
        // attributes.
        let uv_attribute = [wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x2,
            offset: 0,
            shader_location: if key.mode == 0 { 4 } else { 3 },
        }];
        let uv_buffer = key.textured.then_some(wgpu::VertexBufferLayout {
            array_stride: 8,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &uv_attribute,
        });
        let step_mode = if key.mode == 3 {
            wgpu::VertexStepMode::Instance
        } else {
            wgpu::VertexStepMode::Vertex
        };
        let (vs, fs) = (format!("vs_{mode}"), format!("fs_{mode}"));
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("mesh"),
            layout: Some(&self.pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some(&vs),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: stride as u64,
                        step_mode,
                        attributes,
                    }),
                    uv_buffer,
                ],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                front_face: wgpu::FrontFace::Ccw,
                cull_mode: (key.cull && key.mode != 3).then_some(wgpu::Face::Back),
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some(&fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: if key.edl {
                        self.edl.format
                    } else {
                        self.format
                    },
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        cache.insert(key.clone(), pipeline.clone());
        pipeline
    }

    /// Records the mesh's draw into `encoder`: clears `color` to the
    /// background and `depth` to 1, then draws with the settings' camera,
    /// lights, material and mode (supersampling is the caller's business)
    /// into `viewport` (x, y, width, height in pixels; its aspect is the
    /// camera's), then the overlay's lines.
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] for too many lights or a mesh uploaded for
    /// another shading mode.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        mesh: &GpuMesh,
        s: &RenderSettings,
        viewport: [f32; 4],
        overlay: &Overlay<'_>,
    ) -> Result<(), GpuError> {
        self.encode_with(
            device, encoder, color, depth, mesh, s, viewport, overlay, None,
        )
    }

    /// [`Pipelines::encode`] for a mesh (`size: None`) or a point cloud
    /// ([`GpuMesh::upload_points`]) with splats of `size` (pixels of the
    /// target, or a world radius).
    ///
    /// # Errors
    /// As [`Pipelines::encode`], and when `size` does not match what `mesh` is.
    #[allow(clippy::too_many_arguments)]
    pub fn encode_with(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        mesh: &GpuMesh,
        s: &RenderSettings,
        viewport: [f32; 4],
        overlay: &Overlay<'_>,
        size: Option<PointSize>,
    ) -> Result<(), GpuError> {
        let aspect = viewport[2] / viewport[3].max(1.0);
        if mesh.points.is_some() != size.is_some() {
            return Err(GpuError::Unsupported(
                "a point cloud needs a point size, a mesh none".into(),
            ));
        }
        if s.lights.len() > MAX_LIGHTS {
            return Err(GpuError::Unsupported(format!(
                "{} lights (at most {MAX_LIGHTS})",
                s.lights.len()
            )));
        }
        if mesh.points.is_none() && (s.shading == ShadingMode::Flat) != mesh.flat {
            return Err(GpuError::Unsupported(
                "the mesh was uploaded for another shading mode".into(),
            ));
        }
        let mut globals = globals(s, aspect, mesh.colors);
        globals.viewport = viewport;
        if let (Some(size), Some(lit)) = (size, mesh.points) {
            let p11 = s.camera.projection_matrix(aspect).y_axis.y;
            let scale = s.model.x_axis.truncate().length();
            let samples = viewport[3] / s.height.max(1) as f32;
            globals.points = match size {
                PointSize::Pixels(d) => [
                    0.5 * d * samples,
                    0.0,
                    p11 * scale,
                    f32::from(u8::from(lit)),
                ],
                PointSize::World(r) => [r, 1.0, p11 * scale, f32::from(u8::from(lit))],
            };
        }
        let edl_on = s.edl.is_some() && mesh.points.is_some();
        let gamma =
            (self.gamma_in_shader && s.gamma > 0.0 && s.gamma.is_finite() && s.gamma != 1.0)
                .then(|| 1.0 / s.gamma);
        if let Some(g) = gamma.filter(|_| !edl_on) {
            globals.output = [g, 1.0, 0.0, 0.0];
        }
        let triangles = mesh.points.is_none();
        if triangles && s.shading == ShadingMode::Gouraud {
            let shadowed = s.shadows.as_ref().map_or(0, |sh| {
                sh.casting
                    .iter()
                    .take(s.lights.len())
                    .filter(|&&c| c)
                    .count()
            });
            let varyings = device.limits().max_inter_stage_shader_variables;
            let limit = if mesh.textures.is_some() && s.textures {
                gouraud_texture_shadow_limit(varyings)
            } else {
                gouraud_shadow_limit(varyings)
            };
            if shadowed > limit {
                return Err(GpuError::Unsupported(format!(
                    "Gouraud shading with {shadowed} shadowed lights (this device takes {limit}; Phong and flat shading take every light)"
                )));
            }
        }
        // The shadow maps are drawn first, in passes of their own
        // (points cast and receive none, as on the CPU).
        let frame_shadows = if triangles {
            self.shadows.encode(device, encoder, mesh, s)?
        } else {
            None
        };
        let bind = self.bind_globals(device, &globals);
        // The ground's triangles (the last ones) have their own material.
        let ground = s.ground.filter(|_| triangles).map(|gr| {
            let first = (gr.first_triangle as u64 * 3).min(u64::from(mesh.index_count)) as u32;
            let mut gg = globals;
            gg.set_material(&gr.material);
            gg.flags[3] = 0;
            (first, self.bind_globals(device, &gg))
        });
        let key = PipelineKey {
            kinds: s
                .lights
                .iter()
                .map(|l| match l.kind {
                    LightKind::Point { .. } => 0,
                    LightKind::Directional { .. } => 1,
                    LightKind::Spot { .. } => 2,
                })
                .collect(),
            blinn_phong: s.specular == SpecularModel::BlinnPhong,
            two_sided: globals.flags[2] != 0,
            vertex_colors: globals.flags[3] != 0,
            orthographic: globals.eye[3] != 0.0,
            shader_gamma: globals.output[1] != 0.0,
            mode: match (mesh.points, s.shading) {
                (Some(_), _) => 3,
                (None, ShadingMode::Flat) => 0,
                (None, ShadingMode::Gouraud) => 1,
                (None, ShadingMode::Phong) => 2,
            },
            cull: s.cull,
            shadowed: frame_shadows
                .as_ref()
                .map_or_else(Vec::new, |f| f.shadowed.clone()),
            edl: edl_on,
            textured: false,
            texture_ambient: s.texture_ambient,
        };
        let pipeline = self.pipeline(device, &key);
        let textures = mesh.textures.as_ref().filter(|_| triangles && s.textures);
        let texture_pipeline = textures.map(|_| {
            self.pipeline(
                device,
                &PipelineKey {
                    textured: true,
                    ..key.clone()
                },
            )
        });
        let ground_pipeline = ground.as_ref().map(|_| {
            self.pipeline(
                device,
                &PipelineKey {
                    vertex_colors: false,
                    ..key.clone()
                },
            )
        });
        let b = s.background;
        let bg = match gamma {
            Some(g) => b.powf(g),
            None => b,
        };
        let [x, y, w, h] = viewport;
        // With eye-dome lighting the points go to its own target first, in
        // linear values, and its pass draws them into `color`.
        let edl_frame = edl_on.then(|| {
            self.edl.frame(
                device,
                (
                    (x + w).ceil().max(1.0) as u32,
                    (y + h).ceil().max(1.0) as u32,
                ),
            )
        });
        let (first_color, first_depth, first_bg) = match &edl_frame {
            Some(f) => (&f.color, &f.depth, b),
            None => (color, depth, bg),
        };
        let store_depth = if edl_on {
            wgpu::StoreOp::Store
        } else {
            wgpu::StoreOp::Discard
        };
        let mut pass = begin_pass(
            encoder,
            "mesh",
            (first_color, first_bg),
            (first_depth, store_depth),
        );
        pass.set_viewport(x, y, w.max(1.0), h.max(1.0), 0.0, 1.0);
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.set_bind_group(
            1,
            frame_shadows
                .as_ref()
                .map_or(self.shadows.empty(), |f| &f.bind),
            &[],
        );
        pass.set_bind_group(2, self.textures.empty(), &[]);
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        if let Some(t) = &mesh.textures {
            pass.set_vertex_buffer(1, t.uvs.slice(..));
        }
        if mesh.points.is_some() {
            pass.draw(0..3, 0..mesh.vertex_count);
        } else {
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            let mesh_end = ground.as_ref().map_or(mesh.index_count, |g| g.0);
            match (textures, &texture_pipeline) {
                (Some(t), Some(tp)) => {
                    // One draw per run of triangles with one texture (or none).
                    for run in &t.runs {
                        let (a, b) = (run.first * 3, (run.end * 3).min(mesh_end));
                        if a >= b {
                            continue;
                        }
                        match run.texture.and_then(|k| t.views.get(k as usize)) {
                            Some(view) => {
                                pass.set_pipeline(tp);
                                pass.set_bind_group(2, &self.textures.group(device, view), &[]);
                            }
                            None => {
                                pass.set_pipeline(&pipeline);
                                pass.set_bind_group(2, self.textures.empty(), &[]);
                            }
                        }
                        pass.draw_indexed(a..b, 0, 0..1);
                    }
                }
                _ => pass.draw_indexed(0..mesh_end, 0, 0..1),
            }
            if let (Some((first, ground_bind)), Some(ground_pipeline)) = (&ground, &ground_pipeline)
            {
                pass.set_pipeline(ground_pipeline);
                pass.set_bind_group(0, ground_bind, &[]);
                pass.set_bind_group(2, self.textures.empty(), &[]);
                pass.draw_indexed(*first..mesh.index_count, 0, 0..1);
            }
        }
        if let Some(frame) = &edl_frame {
            drop(pass);
            pass = begin_pass(encoder, "edl", (color, bg), (depth, wgpu::StoreOp::Discard));
            pass.set_viewport(x, y, w.max(1.0), h.max(1.0), 0.0, 1.0);
            self.edl.draw(device, &mut pass, frame, s, viewport, gamma);
        }
        self.overlay.draw(
            device,
            &mut pass,
            overlay,
            s.camera.view_projection(aspect),
            s.model,
        );
        Ok(())
    }
}

/// A pass that clears its colour target to `color.1` (linear RGB, opaque)
/// and its depth target to 1, storing the depth as `depth.1` says.
fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    color: (&wgpu::TextureView, Vec3),
    depth: (&wgpu::TextureView, wgpu::StoreOp),
) -> wgpu::RenderPass<'e> {
    let c = color.1;
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color.0,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: f64::from(c.x),
                    g: f64::from(c.y),
                    b: f64::from(c.z),
                    a: 1.0,
                }),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth.0,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: depth.1,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

impl Pipelines {
    /// Group 0 for a frame's uniforms.
    fn bind_globals(&self, device: &wgpu::Device, globals: &Globals) -> wgpu::BindGroup {
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("globals"),
            contents: bytemuck::bytes_of(globals),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        })
    }

    /// Lets go of the shadow maps' texture and the eye-dome lighting
    /// target, which are otherwise kept for the next frame (an offscreen
    /// frame keeps nothing).
    pub fn release_shadow_maps(&self) {
        self.shadows.release();
        self.edl.release();
    }
}

impl GpuRenderer {
    /// Opens a device on the first adapter wgpu offers (`WGPU_BACKEND` and
    /// friends are honoured).
    ///
    /// # Errors
    /// [`GpuError::NoDevice`] when there is no adapter or the device fails.
    pub fn new() -> Result<GpuRenderer, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoDevice(e.to_string()))?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("meshlight"),
            required_limits: GpuRenderer::limits_for(&adapter),
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoDevice(e.to_string()))?;
        Ok(GpuRenderer::with_device(device, queue, info))
    }

    /// An offscreen renderer on a device opened elsewhere (a window's).
    #[must_use]
    pub fn with_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
    ) -> GpuRenderer {
        let format = color_format(info.backend);
        let pipelines = Pipelines::new(&device, format, false);
        GpuRenderer {
            device,
            queue,
            info,
            format,
            pipelines,
            splat: std::sync::OnceLock::new(),
        }
    }

    /// The limits a device for this renderer should ask for: the adapter's
    /// buffer sizes (big meshes), the defaults otherwise.
    #[must_use]
    pub fn limits_for(adapter: &wgpu::Adapter) -> wgpu::Limits {
        wgpu::Limits {
            max_buffer_size: adapter.limits().max_buffer_size,
            max_storage_buffer_binding_size: adapter.limits().max_storage_buffer_binding_size,
            ..wgpu::Limits::default()
        }
    }

    /// The device (to upload meshes with [`GpuMesh::upload`]).
    #[must_use]
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue (to set a splat scene's order with [`GpuSplats::set_order`]).
    #[must_use]
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The adapter, in words (for example "llvmpipe (LLVM 15.0.6, 256 bits) on Vulkan").
    #[must_use]
    pub fn adapter(&self) -> String {
        format!("{} on {:?}", self.info.name, self.info.backend)
    }

    /// Draws the mesh offscreen and reads the image back. The image has the
    /// same layout as the CPU rasterizer's; supersamples are averaged, gamma
    /// applied and values rounded on the CPU, exactly as there.
    ///
    /// # Errors
    /// [`GpuError`] when the scene does not fit (too many lights, the wrong
    /// buffers for the shading mode) or the readback fails.
    pub fn render(&self, mesh: &GpuMesh, s: &RenderSettings) -> Result<Image, GpuError> {
        Ok(self.render_with_stats(mesh, s)?.0)
    }

    /// [`GpuRenderer::render`], and where its time went.
    ///
    /// # Errors
    /// As [`GpuRenderer::render`].
    pub fn render_with_stats(
        &self,
        mesh: &GpuMesh,
        s: &RenderSettings,
    ) -> Result<(Image, GpuStats), GpuError> {
        self.render_overlaid(mesh, s, &Overlay::default())
    }

    /// [`GpuRenderer::render_with_stats`] with lines drawn over the mesh (a
    /// viewer's screenshot).
    ///
    /// # Errors
    /// As [`GpuRenderer::render`].
    pub fn render_overlaid(
        &self,
        mesh: &GpuMesh,
        s: &RenderSettings,
        overlay: &Overlay<'_>,
    ) -> Result<(Image, GpuStats), GpuError> {
        self.render_inner(mesh, s, overlay, None)
    }

    /// Renders a point cloud ([`GpuMesh::upload_points`]) with splats of
    /// `size`, like `meshlight_raster::render_points`.
    ///
    /// # Errors
    /// As [`GpuRenderer::render`].
    pub fn render_points(
        &self,
        mesh: &GpuMesh,
        s: &RenderSettings,
        overlay: &Overlay<'_>,
        size: PointSize,
    ) -> Result<(Image, GpuStats), GpuError> {
        self.render_inner(mesh, s, overlay, Some(size))
    }

    /// Submits `encoder` and waits for the GPU to finish it; its time in ms.
    fn submit_and_wait(&self, encoder: wgpu::CommandEncoder) -> Result<f64, GpuError> {
        let t = web_time::Instant::now();
        self.queue.submit([encoder.finish()]);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        Ok(t.elapsed().as_secs_f64() * 1000.0)
    }

    /// Copies a float colour texture (`Rgba32Float` or `Rgba16Float`) of
    /// `w` x `h` to the CPU, row by row, as RGBA.
    fn read_texture(
        &self,
        texture: &wgpu::Texture,
        w: u32,
        h: u32,
    ) -> Result<Vec<[f32; 4]>, GpuError> {
        let half = texture.format() == wgpu::TextureFormat::Rgba16Float;
        let bytes_per_pixel = if half { 8u32 } else { 16 };
        let row = (w * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(row) * u64::from(h),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let pixels = (0..h)
            .flat_map(|y| {
                let r = &data[(y * row) as usize..][..(w * bytes_per_pixel) as usize];
                if half {
                    r.chunks_exact(8)
                        .map(|p| {
                            let c = |k: usize| f16_to_f32(u16::from_le_bytes([p[k], p[k + 1]]));
                            [c(0), c(2), c(4), c(6)]
                        })
                        .collect::<Vec<_>>()
                } else {
                    bytemuck::cast_slice::<u8, [f32; 4]>(r).to_vec()
                }
            })
            .collect();
        drop(data);
        readback.unmap();
        Ok(pixels)
    }

    /// Draws a splat scene ([`GpuSplats::upload`], its order set) as
    /// `camera` sees it on a `width` x `height` image, `samples` x
    /// `samples` supersampled, over `background`: the same image as
    /// `meshlight_splat::render` (averaged, clamped and rounded as the
    /// pipeline's CPU path resolves it).
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] for a target larger than the device
    /// allows; [`GpuError::Readback`] when reading it back fails.
    pub fn render_splats(
        &self,
        splats: &GpuSplats,
        camera: &meshlight_shading::Camera,
        size: (u32, u32),
        samples: u32,
        background: Vec3,
    ) -> Result<(Image, GpuStats), GpuError> {
        let s = samples.max(1);
        let (w, h) = (size.0 * s, size.1 * s);
        let limit = self.device.limits().max_texture_dimension_2d;
        if w > limit || h > limit {
            return Err(GpuError::Unsupported(format!(
                "{w}x{h} samples (the device allows {limit} per side)"
            )));
        }
        let target = target_texture(
            &self.device,
            "splat target",
            (w, h),
            SPLAT_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let view = target.create_view(&Default::default());
        let proj = meshlight_splat::Projection2::new(camera, w, h);
        let pipeline = self
            .splat
            .get_or_init(|| SplatPipeline::new(&self.device, SPLAT_FORMAT));
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        pipeline.encode(&self.device, &mut encoder, &view, (w, h), splats, &proj);
        let draw_ms = self.submit_and_wait(encoder)?;
        let t = web_time::Instant::now();
        let px = self.read_texture(&target, w, h)?;
        let readback_ms = t.elapsed().as_secs_f64() * 1000.0;
        let t = web_time::Instant::now();
        // The background behind what alpha is left, the samples averaged.
        let (ow, n) = (size.0 as usize, s as usize);
        let mut rgba = vec![0u8; ow * size.1 as usize * 4];
        rgba.par_chunks_exact_mut(4 * ow)
            .enumerate()
            .for_each(|(y, out)| {
                for (x, o) in out.chunks_exact_mut(4).enumerate() {
                    let mut acc = Vec3::ZERO;
                    for sy in 0..n {
                        for sx in 0..n {
                            let p = px[(y * n + sy) * ow * n + x * n + sx];
                            acc += Vec3::new(p[0], p[1], p[2]) + (1.0 - p[3]) * background;
                        }
                    }
                    let c = acc / (n * n) as f32;
                    let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    o.copy_from_slice(&[byte(c.x), byte(c.y), byte(c.z), 255]);
                }
            });
        let stats = GpuStats {
            draw_ms,
            readback_ms,
            resolve_ms: t.elapsed().as_secs_f64() * 1000.0,
        };
        Ok((
            Image {
                width: size.0,
                height: size.1,
                rgba,
            },
            stats,
        ))
    }

    fn render_inner(
        &self,
        mesh: &GpuMesh,
        s: &RenderSettings,
        overlay: &Overlay<'_>,
        size: Option<PointSize>,
    ) -> Result<(Image, GpuStats), GpuError> {
        let samples = s.samples.max(1);
        let (w, h) = (s.width * samples, s.height * samples);
        let limit = self.device.limits().max_texture_dimension_2d;
        if w > limit || h > limit {
            return Err(GpuError::Unsupported(format!(
                "{w}x{h} samples (the device allows {limit} per side)"
            )));
        }
        let target = |format, usage| target_texture(&self.device, "target", (w, h), format, usage);
        let color = target(
            self.format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = target(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let color_view = color.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        self.pipelines.encode_with(
            &self.device,
            &mut encoder,
            &color_view,
            &depth_view,
            mesh,
            s,
            [0.0, 0.0, w as f32, h as f32],
            overlay,
            size,
        )?;
        // The draw is timed on its own (submitted and waited for), then the copy.
        let draw_ms = self.submit_and_wait(encoder)?;
        self.pipelines.release_shadow_maps();
        let t = web_time::Instant::now();
        let samples_rgb: Vec<Vec3> = self
            .read_texture(&color, w, h)?
            .into_iter()
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect();
        let readback_ms = t.elapsed().as_secs_f64() * 1000.0;
        let t = web_time::Instant::now();
        let image = resolve(&samples_rgb, s);
        let stats = GpuStats {
            draw_ms,
            readback_ms,
            resolve_ms: t.elapsed().as_secs_f64() * 1000.0,
        };
        Ok((image, stats))
    }
}

/// Averages each pixel's samples, applies gamma and rounds to 8 bits, as the
/// CPU rasterizer's resolve does.
fn resolve(samples: &[Vec3], s: &RenderSettings) -> Image {
    let n = s.samples.max(1) as usize;
    let (w, h) = (s.width as usize, s.height as usize);
    let inv_gamma = s.inverse_gamma();
    let scale = 1.0 / (n * n) as f32;
    let mut rgba = vec![0u8; w * h * 4];
    for y in 0..h {
        for x in 0..w {
            let mut acc = Vec3::ZERO;
            for sy in 0..n {
                for sx in 0..n {
                    acc += samples[(y * n + sy) * w * n + x * n + sx];
                }
            }
            let i = 4 * (y * w + x);
            rgba[i..i + 4].copy_from_slice(&encode_pixel(acc, scale, inv_gamma));
        }
    }
    Image {
        width: s.width,
        height: s.height,
        rgba,
    }
}

fn globals(s: &RenderSettings, aspect: f32, has_colors: bool) -> Globals {
    let view_proj = s.camera.view_projection(aspect);
    let normal = s.normal_matrix();
    let mut lights = [GpuLight::zeroed(); MAX_LIGHTS];
    for (slot, l) in lights.iter_mut().zip(&s.lights) {
        let (kind, position, direction, cutoff, exponent) = match l.kind {
            LightKind::Point { position } => (0, position, Vec3::ZERO, 180.0, 0.0),
            LightKind::Directional { direction } => (1, Vec3::ZERO, direction, 180.0, 0.0),
            LightKind::Spot {
                position,
                direction,
                cutoff_degrees,
                exponent,
            } => (2, position, direction, cutoff_degrees, exponent),
        };
        *slot = GpuLight {
            kind: [kind, 0, 0, 0],
            position: v4(position, 1.0),
            direction: v4(direction, 0.0),
            intensity: v4(l.intensity, 0.0),
            ambient: v4(l.ambient, 0.0),
            attenuation: [
                l.attenuation.constant,
                l.attenuation.linear,
                l.attenuation.quadratic,
                0.0,
            ],
            // The same cosine the Rust reference computes.
            spot: [
                cutoff.clamp(0.0, 180.0).to_radians().cos(),
                exponent,
                0.0,
                0.0,
            ],
        };
    }
    let mut g = Globals {
        mvp: (view_proj * s.model).to_cols_array_2d(),
        model: s.model.to_cols_array_2d(),
        normal_matrix: Mat4::from_mat3(normal).to_cols_array_2d(),
        eye: v4(
            s.camera.eye,
            if matches!(s.camera.projection, Projection::Orthographic { .. }) {
                1.0
            } else {
                0.0
            },
        ),
        back: v4(s.camera.backward(), 0.0),
        mat_ambient: [0.0; 4],
        mat_diffuse: [0.0; 4],
        mat_specular: [0.0; 4],
        flags: [
            match s.shading {
                ShadingMode::Flat => 0,
                ShadingMode::Gouraud => 1,
                ShadingMode::Phong => 2,
            },
            match s.specular {
                SpecularModel::Phong => 0,
                SpecularModel::BlinnPhong => 1,
            },
            u32::from(s.two_sided),
            // As on the CPU: colours replace the material only when the mesh has them.
            u32::from(s.vertex_colors && has_colors),
        ],
        counts: [s.lights.len() as u32, 0, 0, 0],
        output: [1.0, 0.0, 0.0, 0.0],
        points: [0.0; 4],
        viewport: [0.0; 4],
        lights,
    };
    g.set_material(&s.material);
    g
}

impl Globals {
    /// The material's ρa, ρd, ρsp and f.
    fn set_material(&mut self, m: &meshlight_shading::Material) {
        self.mat_ambient = v4(m.ambient, 0.0);
        self.mat_diffuse = v4(m.diffuse, 0.0);
        self.mat_specular = v4(m.specular, m.shininess);
    }
}

impl GpuMesh {
    /// Copies a mesh to the device, once: its vertices and indices, laid out
    /// for flat shading when `flat` (see [`GpuMesh`]), for Gouraud and Phong
    /// shading otherwise, and its textures (through `queue`) with a uv per
    /// vertex, the triangles grouped by texture.
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] when the buffers exceed the device's limits
    /// or smooth shading has no normals.
    pub fn upload(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mesh: &RasterMesh<'_>,
        flat: bool,
    ) -> Result<GpuMesh, GpuError> {
        let p = mesh.positions;
        let too_many = || GpuError::Unsupported("more than 2^32 vertices or indices".into());
        let count = u32::try_from(mesh.indices.len()).map_err(|_| too_many())?;
        let tex = mesh
            .texture
            .filter(|t| !t.set.textures.is_empty() && t.uvs.len() == p.len());
        // Textured: the triangles grouped by texture (`order`: new position
        // to original triangle).
        let (order, runs) = match tex {
            Some(t) => texture::groups(t.set, mesh.indices.len() / 3),
            None => (None, Vec::new()),
        };
        let reordered: Option<Vec<u32>> = order.as_ref().map(|o| {
            o.par_iter()
                .flat_map_iter(|&t| {
                    mesh.indices[3 * t as usize..3 * t as usize + 3]
                        .iter()
                        .copied()
                })
                .collect()
        });
        let indices_in: &[u32] = reordered.as_deref().unwrap_or(mesh.indices);
        let original = |t: usize| order.as_ref().map_or(t, |o| o[t] as usize);
        let mut uv_source: Option<Vec<u32>> = None;
        let (vertices, indices, vertex_count) = if flat {
            let mut layout = provoking::provoking(indices_in, p.len()).ok_or_else(too_many)?;
            if device.adapter_info().backend == wgpu::Backend::Gl {
                // OpenGL takes a flat input from the triangle's last vertex:
                // the triangle's own corner goes last (a rotation keeps the
                // winding).
                for t in layout.indices.chunks_exact_mut(3) {
                    t.rotate_left(1);
                }
            }
            let v: Vec<Vertex> = layout
                .source
                .par_iter()
                .zip(&layout.provokes)
                .map(|(&src, &t)| {
                    let mut vertex = Vertex {
                        position: p[src as usize].to_array(),
                        normal: [0.0; 3],
                        color: [255; 4],
                        flat_point: [0.0; 3],
                    };
                    if t != provoking::NONE {
                        let t = t as usize;
                        let corners = corners_of(&indices_in[3 * t..3 * t + 3]);
                        let (n, at) = flat_of(mesh, original(t), corners);
                        vertex.normal = n.to_array();
                        vertex.color = mean_color(mesh, corners);
                        vertex.flat_point = at.to_array();
                    }
                    vertex
                })
                .collect();
            let vb = make_buffer(device, bytemuck::cast_slice(&v), wgpu::BufferUsages::VERTEX)?;
            if tex.is_some() {
                uv_source = Some(layout.source.clone());
            }
            (vb, index_buffer(device, &layout.indices)?, v.len())
        } else {
            let normals = mesh.normals.ok_or_else(|| {
                GpuError::Unsupported("Gouraud and Phong shading need vertex normals".into())
            })?;
            let v: Vec<SmoothVertex> = (0..p.len())
                .into_par_iter()
                .map(|i| SmoothVertex {
                    position: p[i].to_array(),
                    normal: normals[i].to_array(),
                    color: vertex_color(mesh, i),
                })
                .collect();
            let vb = make_buffer(device, bytemuck::cast_slice(&v), wgpu::BufferUsages::VERTEX)?;
            (vb, index_buffer(device, indices_in)?, v.len())
        };
        let textures = match tex {
            Some(t) => {
                let uvs: Vec<[f32; 2]> = match &uv_source {
                    Some(src) => src
                        .par_iter()
                        .map(|&i| t.uvs[i as usize].to_array())
                        .collect(),
                    None => t.uvs.par_iter().map(|u| u.to_array()).collect(),
                };
                Some(MeshTextures {
                    uvs: make_buffer(
                        device,
                        bytemuck::cast_slice(&uvs),
                        wgpu::BufferUsages::VERTEX,
                    )?,
                    views: t
                        .set
                        .textures
                        .iter()
                        .map(|x| texture::upload(device, queue, x))
                        .collect(),
                    runs,
                })
            }
            None => None,
        };
        Ok(GpuMesh {
            vertices,
            indices,
            index_count: count,
            vertex_count: u32::try_from(vertex_count).map_err(|_| too_many())?,
            flat,
            colors: mesh.colors.is_some(),
            points: None,
            textures,
        })
    }

    /// Copies a point cloud to the device, once: one instance per point
    /// (28 bytes: position, normal, colour; three vertices each, a triangle
    /// around its disc), drawn as splats by
    /// [`Pipelines::encode_with`].
    ///
    /// # Errors
    /// [`GpuError::Unsupported`] when there are no points or the buffers
    /// exceed the device's limits.
    pub fn upload_points(
        device: &wgpu::Device,
        points: &meshlight_raster::RasterPoints<'_>,
    ) -> Result<GpuMesh, GpuError> {
        let p = points.positions;
        if p.is_empty() {
            return Err(GpuError::Unsupported("no points".into()));
        }
        let count = u32::try_from(p.len())
            .map_err(|_| GpuError::Unsupported("more than 2^32 points".into()))?;
        let v: Vec<SmoothVertex> = (0..p.len())
            .into_par_iter()
            .map(|i| SmoothVertex {
                position: p[i].to_array(),
                normal: points.normals.map_or([0.0; 3], |n| n[i].to_array()),
                color: points.colors.map_or([255; 4], |c| c[i]),
            })
            .collect();
        let vertices = make_buffer(device, bytemuck::cast_slice(&v), wgpu::BufferUsages::VERTEX)?;
        Ok(GpuMesh {
            vertices,
            indices: index_buffer(device, &[0, 0, 0])?,
            index_count: 0,
            vertex_count: count,
            flat: false,
            colors: points.colors.is_some(),
            points: Some(points.normals.is_some()),
            textures: None,
        })
    }

    /// The size of one vertex in the vertex buffer.
    fn stride(&self) -> u64 {
        if self.flat {
            std::mem::size_of::<Vertex>() as u64
        } else {
            std::mem::size_of::<SmoothVertex>() as u64
        }
    }

    /// How many vertices the mesh has on the device (for flat shading, about
    /// one per triangle).
    #[must_use]
    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    /// Bytes this mesh holds on the device.
    #[must_use]
    pub fn bytes(&self) -> u64 {
        self.vertices.size()
            + self.indices.size()
            + self.textures.as_ref().map_or(0, |t| {
                t.uvs.size()
                    + t.views
                        .iter()
                        .map(|v| {
                            let t = v.texture();
                            // The mip chain adds a third.
                            u64::from(t.width()) * u64::from(t.height()) * 16 / 3
                        })
                        .sum::<u64>()
            })
    }

    /// Whether the mesh was uploaded with textures.
    #[must_use]
    pub fn textured(&self) -> bool {
        self.textures.is_some()
    }
}

/// The mean of a triangle's vertex colours, as the CPU averages them (in
/// floats), rounded to 8 bits (exact enough for 8-bit output).
fn mean_color(mesh: &RasterMesh<'_>, [a, b, c]: [usize; 3]) -> [u8; 4] {
    let [ca, cb, cc] = [a, b, c].map(|i| vertex_color(mesh, i));
    let avg =
        |k: usize| ((f32::from(ca[k]) + f32::from(cb[k]) + f32::from(cc[k])) / 3.0).round() as u8;
    [avg(0), avg(1), avg(2), 255]
}

/// Vertex `i`'s colour, white when the mesh has none.
fn vertex_color(mesh: &RasterMesh<'_>, i: usize) -> [u8; 4] {
    mesh.colors.map_or([255; 4], |c| c[i])
}

/// Triangle `t`'s flat normal and point: the polygon's when the mesh has them,
/// the triangle's own otherwise.
fn flat_of(mesh: &RasterMesh<'_>, t: usize, [a, b, c]: [usize; 3]) -> (Vec3, Vec3) {
    let p = mesh.positions;
    let n = mesh
        .flat_normals
        .map_or_else(|| (p[b] - p[a]).cross(p[c] - p[a]), |ns| ns[t]);
    let at = mesh
        .flat_points
        .map_or_else(|| (p[a] + p[b] + p[c]) / 3.0, |ps| ps[t]);
    (n, at)
}

fn corners_of(tri: &[u32]) -> [usize; 3] {
    [tri[0] as usize, tri[1] as usize, tri[2] as usize]
}

/// An index buffer (wgpu wants one that is not empty, even for no triangles).
fn index_buffer(device: &wgpu::Device, indices: &[u32]) -> Result<wgpu::Buffer, GpuError> {
    let idx: &[u32] = if indices.is_empty() { &[0] } else { indices };
    make_buffer(device, bytemuck::cast_slice(idx), wgpu::BufferUsages::INDEX)
}

/// A buffer holding `contents`, or an error when it exceeds the device's limit.
fn make_buffer(
    device: &wgpu::Device,
    contents: &[u8],
    usage: wgpu::BufferUsages,
) -> Result<wgpu::Buffer, GpuError> {
    let max = device.limits().max_buffer_size;
    if contents.len() as u64 > max {
        return Err(GpuError::Unsupported(format!(
            "the mesh needs {:.1} MB in one buffer, and this GPU allows {:.1} MB: too big to draw here \
             ({} bytes, the device's max_buffer_size is {max})",
            contents.len() as f64 / 1e6,
            max as f64 / 1e6,
            contents.len()
        )));
    }
    Ok(
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents,
            usage,
        }),
    )
}
