// The lecture's local illumination model, mirroring the Rust reference in
// meshlight-shading (crates/meshlight-shading/src/model.rs) function by function.
//
//   I = sum over lights of  I_a rho_a + max(0, I_s rho_d (s.m)) + max(0, I_s rho_sp (r.v)^f)
//   r = -s + 2 (s.m) m   (Phong);   (r.v) -> (h.m), h = (s + v) / |s + v|   (Blinn-Phong)

struct Light {
    // x: kind (0 point, 1 directional, 2 spot)
    kind: vec4<u32>,
    position: vec4<f32>,
    direction: vec4<f32>,
    intensity: vec4<f32>,
    ambient: vec4<f32>,
    // x, y, z: k_c, k_l, k_q
    attenuation: vec4<f32>,
    // x: cos(cutoff), y: exponent e
    spot: vec4<f32>,
}

struct Globals {
    // The object -> clip matrix, computed on the CPU exactly as the rasterizer does.
    mvp: mat4x4<f32>,
    model: mat4x4<f32>,
    normal_matrix: mat4x4<f32>,
    // xyz: eye; w: 1 for an orthographic camera
    eye: vec4<f32>,
    // xyz: the camera's backward direction
    back: vec4<f32>,
    mat_ambient: vec4<f32>,
    mat_diffuse: vec4<f32>,
    // xyz: rho_sp; w: the exponent f
    mat_specular: vec4<f32>,
    // x: shading (0 flat, 1 Gouraud, 2 Phong); y: specular (0 Phong, 1 Blinn-Phong);
    // z: two-sided; w: vertex colours
    flags: vec4<u32>,
    // x: number of lights
    counts: vec4<u32>,
    // x: 1/gamma; y: 1 when the shader applies it (a window), 0 when the CPU does
    output: vec4<f32>,
    // Points: x: the splat's radius in target pixels, or in world units when
    // y is 1; z: the projection's y scale times the model's scale; w: 1 when
    // the points have normals (else they are drawn unlit)
    points: vec4<f32>,
    // The viewport: x, y, width, height in target pixels
    viewport: vec4<f32>,
    lights: array<Light, 16>,
}

@group(0) @binding(0) var<uniform> g: Globals;

// Shadows (an extension of the lecture's model; see meshlight-raster's
// shadow module, which this mirrors): each shadowed light's map faces are
// layers of one depth texture array.
struct ShadowLight {
    // x: its first layer; y: 1 for a cube; z: the filter radius r; w: 1 when
    // the bias is fixed
    info: vec4<u32>,
    // x: a texel's world size, or its size at distance 1; y: 1 when it grows
    // with distance; z: the fixed bias in texels; w: the map's side
    params: vec4<f32>,
    // xyz: the unit source vector (w 0) or the light's position (w 1)
    source: vec4<f32>,
}

struct ShadowGlobals {
    lights: array<ShadowLight, 16>,
    // World to light clip space, per layer.
    faces: array<mat4x4<f32>, 96>,
}

@group(1) @binding(0) var shadow_maps: texture_depth_2d_array;
@group(1) @binding(1) var shadow_compare: sampler_comparison;
@group(1) @binding(2) var<uniform> sg: ShadowGlobals;

struct Material {
    ambient: vec3<f32>,
    diffuse: vec3<f32>,
    specular: vec3<f32>,
    shininess: f32,
}

// Mirrors Material::with_color: a vertex colour replaces rho_a and rho_d.
fn material(color: vec3<f32>) -> Material {
    var m = Material(g.mat_ambient.xyz, g.mat_diffuse.xyz, g.mat_specular.xyz, g.mat_specular.w);
    if (VERTEX_COLORS) {
        m.ambient = color;
        m.diffuse = color;
    }
    return m;
}

const BIG: f32 = 3.0e38;

// Mirrors pow_exponent: x^f for x in [0, 1], f >= 0 (x^0 = 1).
fn pow_exponent(x: f32, f: f32) -> f32 {
    if (f == 0.0) {
        return 1.0;
    }
    if (x <= 0.0) {
        return 0.0;
    }
    return pow(x, f);
}

// Mirrors Attenuation::factor.
fn attenuation(a: vec4<f32>, d: f32) -> f32 {
    let den = a.x + a.y * d + a.z * d * d;
    if (den > 0.0 && den < BIG) {
        return 1.0 / den;
    }
    return 0.0;
}

struct Source {
    s: vec3<f32>,
    intensity: vec3<f32>,
    ok: bool,
}

// Mirrors glam's try_normalize (zero or non-finite length: none), with the
// reference's shortcut for vectors already of unit length.
fn unit(d: vec3<f32>) -> vec4<f32> {
    let l2 = dot(d, d);
    if (abs(l2 - 1.0) <= 1e-6) {
        return vec4<f32>(d, 1.0);
    }
    let len = sqrt(l2);
    if (len > 0.0 && len < BIG) {
        return vec4<f32>(d / len, 1.0);
    }
    return vec4<f32>(0.0);
}

// The pipeline is built for one scene: it appends BLINN_PHONG, TWO_SIDED,
// VERTEX_COLORS, ORTHOGRAPHIC and SHADER_GAMMA as constants (a software
// rasterizer pays for a uniform branch on every fragment), and `sum_lights`.

// Mirrors meshlight_shading::source_vector, one function per light kind:
// the pipeline is specialised for the scene's lights (see `shade_unit`), so
// a software rasterizer does not evaluate every kind's branch per fragment.
fn source_directional(l: Light, p: vec3<f32>) -> Source {
    let s = unit(-l.direction.xyz);
    if (s.w == 0.0) {
        return Source(vec3<f32>(0.0), vec3<f32>(0.0), false);
    }
    return Source(s.xyz, l.intensity.xyz, true);
}

fn source_point(l: Light, p: vec3<f32>) -> Source {
    let to = l.position.xyz - p;
    let d = length(to);
    if (!(d > 0.0 && d < BIG)) {
        return Source(vec3<f32>(0.0), vec3<f32>(0.0), false);
    }
    return Source(to / d, l.intensity.xyz * attenuation(l.attenuation, d), true);
}

fn source_spot(l: Light, p: vec3<f32>) -> Source {
    var out = source_point(l, p);
    let axis = unit(l.direction.xyz);
    if (!out.ok || axis.w == 0.0) {
        return Source(vec3<f32>(0.0), vec3<f32>(0.0), false);
    }
    let cos_beta = dot(-out.s, axis.xyz);
    if (cos_beta < l.spot.x) {
        return Source(vec3<f32>(0.0), vec3<f32>(0.0), false);
    }
    out.intensity = out.intensity * pow_exponent(max(cos_beta, 0.0), max(l.spot.y, 0.0));
    return out;
}

// A light's terms at a point: the ambient one, and the direct ones
// (diffuse + specular), which its visibility scales.
struct Parts {
    ambient: vec3<f32>,
    direct: vec3<f32>,
}

// A light's three terms apart (textures multiply the diffuse one only).
struct Split {
    ambient: vec3<f32>,
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

// Mirrors meshlight_shading::light_terms, given the light's source vector
// at p. BLINN_PHONG is a constant the pipeline is built with (Phong's r·v
// otherwise).
fn light_parts(l: Light, src: Source, m: vec3<f32>, v: vec3<f32>, mat: Material) -> Parts {
    let t = light_split(l, src, m, v, mat);
    return Parts(t.ambient, t.diffuse + t.specular);
}

fn light_split(l: Light, src: Source, m: vec3<f32>, v: vec3<f32>, mat: Material) -> Split {
    let ambient = l.ambient.xyz * mat.ambient;
    if (!src.ok) {
        return Split(ambient, vec3<f32>(0.0), vec3<f32>(0.0));
    }
    let sm = dot(src.s, m);
    let diffuse = max(src.intensity * mat.diffuse * sm, vec3<f32>(0.0));
    var specular = vec3<f32>(0.0);
    if (sm > 0.0) {
        var c = 0.0;
        if (!BLINN_PHONG) {
            let r = -src.s + 2.0 * sm * m;
            c = dot(r, v);
        } else {
            let h = src.s + v;
            let len = length(h);
            if (len > 0.0 && len < BIG) {
                c = dot(h / len, m);
            }
        }
        if (c > 0.0) {
            let f = max(mat.shininess, 0.0);
            specular = max(src.intensity * mat.specular * pow_exponent(min(c, 1.0), f), vec3<f32>(0.0));
        }
    }
    return Split(ambient, diffuse, specular);
}

// Textures (the rasterizer's textured_terms): the texel is rho_d (and
// rho_a when TEXTURE_AMBIENT), so each light is evaluated with rho_a =
// rho_d = 1 and the sum is texel * lit + rest, exactly.
@group(2) @binding(0) var base_color: texture_2d<f32>;
@group(2) @binding(1) var base_sampler: sampler;

struct Textured {
    lit: vec3<f32>,
    rest: vec3<f32>,
}

// The material a texel multiplies: rho_a = rho_d = 1, rho_sp and f the scene's.
fn white() -> Material {
    return Material(vec3<f32>(1.0), vec3<f32>(1.0), g.mat_specular.xyz, g.mat_specular.w);
}

// Adds one light's split terms (its direct ones scaled by `seen`).
fn add_split(acc: Textured, t: Split, seen: f32) -> Textured {
    var out = acc;
    if (TEXTURE_AMBIENT) {
        out.lit = out.lit + t.ambient;
    } else {
        out.rest = out.rest + t.ambient * g.mat_ambient.xyz;
    }
    out.lit = out.lit + seen * t.diffuse;
    out.rest = out.rest + seen * t.specular;
    return out;
}

// The texel at uv (trilinear, repeating; the sampler is made so).
fn texel(uv: vec2<f32>) -> vec3<f32> {
    return textureSample(base_color, base_sampler, uv).rgb;
}

// The sum of a light's three terms (light_terms(...).sum() in Rust).
fn light_terms(l: Light, src: Source, m: vec3<f32>, v: vec3<f32>, mat: Material) -> vec3<f32> {
    let t = light_parts(l, src, m, v, mat);
    return t.ambient + t.direct;
}

// Mirrors ShadowFrame::face_of: the cube face that sees direction d.
fn face_of(d: vec3<f32>) -> u32 {
    let a = abs(d);
    if (a.x >= a.y && a.x >= a.z) {
        return select(0u, 1u, d.x < 0.0);
    }
    if (a.y >= a.z) {
        return select(2u, 3u, d.y < 0.0);
    }
    return select(4u, 5u, d.z < 0.0);
}

// Mirrors ShadowMap::visibility: how much of light i reaches world point p
// with normal n, the share of the (2r + 1)^2 texels around the biased point
// whose depth is not nearer the light (1 outside the map).
fn shadow_visibility(i: u32, p: vec3<f32>, n_in: vec3<f32>) -> f32 {
    let sl = sg.lights[i];
    let n = unit(n_in).xyz;
    var s = sl.source.xyz;
    if (sl.source.w != 0.0) {
        s = unit(sl.source.xyz - p).xyz;
    }
    let c = clamp(dot(n, s), -1.0, 1.0);
    let sn = sqrt(max(1.0 - c * c, 0.0));
    var texel = sl.params.x;
    if (sl.params.y != 0.0) {
        let d = p - sl.source.xyz;
        if (sl.info.y != 0u) {
            let a = abs(d);
            texel = sl.params.x * max(a.x, max(a.y, a.z));
        } else {
            texel = sl.params.x * length(d);
        }
    }
    let r = min(sl.info.z, 64u);
    var b = sl.params.z;
    if (sl.info.w == 0u) {
        // Mirrors bias_texels.
        var tn = 1e3;
        if (c > 1e-3) {
            tn = sn / c;
        }
        let rf = f32(r);
        b = min(1.0 + (1.0 + rf) * tn, 8.0 + 4.0 * rf);
    }
    let q = p + n * (texel * sn) + s * (texel * b);
    var layer = sl.info.x;
    if (sl.info.y != 0u) {
        layer = layer + face_of(q - sl.source.xyz);
    }
    let h = sg.faces[layer] * vec4<f32>(q, 1.0);
    if (h.w <= 0.0) {
        return 1.0;
    }
    let z0 = h.z / h.w;
    // Nearer than the near plane (or NaN): lit. Beyond the far plane:
    // compared as at it.
    if (!(z0 >= 0.0)) {
        return 1.0;
    }
    let z = min(z0, 1.0);
    let size = sl.params.w;
    let sx = (h.x / h.w * 0.5 + 0.5) * size;
    let sy = (0.5 - h.y / h.w * 0.5) * size;
    if (!(abs(sx) < 1e9 && abs(sy) < 1e9)) {
        return 1.0;
    }
    let tx = i32(floor(sx));
    let ty = i32(floor(sy));
    let ri = i32(r);
    let side = i32(size);
    var seen = 0.0;
    var all = 0.0;
    for (var y = ty - ri; y <= ty + ri; y = y + 1) {
        for (var x = tx - ri; x <= tx + ri; x = x + 1) {
            all = all + 1.0;
            if (x < 0 || y < 0 || x >= side || y >= side) {
                seen = seen + 1.0;
                continue;
            }
            let uv = (vec2<f32>(f32(x), f32(y)) + 0.5) / size;
            seen = seen + textureSampleCompareLevel(shadow_maps, shadow_compare, uv, layer, z);
        }
    }
    return seen / all;
}

// Mirrors meshlight_shading::shade_unit: the sum over all lights, clamped.
// The pipeline appends `fn sum_lights`, one light_terms call per light of
// the scene with its kind's source function (written by Pipelines).
fn shade_unit(p: vec3<f32>, m: vec3<f32>, v: vec3<f32>, mat: Material) -> vec3<f32> {
    return clamp(sum_lights(p, m, v, mat), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Mirrors meshlight_shading::shade_unit_visible: shade_unit with each
// shadowed light's direct terms scaled by its visibility at point q with
// normal nq (`sum_lights_seen` is appended like `sum_lights`).
fn shade_seen(p: vec3<f32>, m: vec3<f32>, v: vec3<f32>, mat: Material, q: vec3<f32>, nq: vec3<f32>) -> vec3<f32> {
    return clamp(sum_lights_seen(p, m, v, mat, q, nq), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Mirrors Camera::view_vector_with.
fn view_vector(p: vec3<f32>) -> vec3<f32> {
    if (ORTHOGRAPHIC) {
        return g.back.xyz;
    }
    let u = unit(g.eye.xyz - p);
    if (u.w == 0.0) {
        return g.back.xyz;
    }
    return u.xyz;
}

// Mirrors the rasterizer's towards_eye: a back face's normal is turned
// round only when it faces away from the eye (its winding may be wrong
// where its normal is right).
fn towards_eye(n: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    if (dot(n, v) < 0.0) {
        return -n;
    }
    return n;
}

// Mirrors the rasterizer's world_normal: the normal matrix, then normalised (zero stays zero).
fn world_normal(n: vec3<f32>) -> vec3<f32> {
    let w = (g.normal_matrix * vec4<f32>(n, 0.0)).xyz;
    let len = length(w);
    if (len > 0.0 && len < BIG) {
        return w / len;
    }
    return vec3<f32>(0.0);
}

// An indexed vertex (Gouraud and Phong: 28 bytes).
struct VIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
}

// A flat-shading vertex (40 bytes): for the triangle it is first in (its
// provoking vertex), that face's normal and colour, and
struct FlatIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    // the point where the face's equation is evaluated.
    @location(3) flat_point: vec3<f32>,
}

// The fragment's final value: linear, or with the output gamma for a window.
fn output(c: vec3<f32>) -> vec4<f32> {
    if (SHADER_GAMMA) {
        return vec4<f32>(pow(c, vec3<f32>(g.output.x)), 1.0);
    }
    return vec4<f32>(c, 1.0);
}

// One pair of entry points per shading mode, each passing only what its
// fragments need (interpolating unused values costs a software rasterizer dearly).

struct PhongOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
}

// Phong: the normal (in world space) and the point are interpolated and the
// equation is evaluated per fragment, like the rasterizer's ShadingMode::Phong.
@vertex
fn vs_phong(in: VIn) -> PhongOut {
    var out: PhongOut;
    out.clip = g.mvp * vec4<f32>(in.position, 1.0);
    out.world = (g.model * vec4<f32>(in.position, 1.0)).xyz;
    out.normal = (g.normal_matrix * vec4<f32>(in.normal, 0.0)).xyz;
    out.color = in.color.rgb;
    return out;
}

// Phong's fragment normal: the interpolated one normalised (zero stays
// zero), turned towards the eye on a back face lit two-sided.
fn phong_normal(normal: vec3<f32>, v: vec3<f32>, front: bool) -> vec3<f32> {
    var n = normal;
    let len = length(n);
    if (len > 0.0 && len < BIG) {
        n = n / len;
    } else {
        n = vec3<f32>(0.0);
    }
    if (TWO_SIDED && !front) {
        n = towards_eye(n, v);
    }
    return n;
}

@fragment
fn fs_phong(in: PhongOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let v = view_vector(in.world);
    let n = phong_normal(in.normal, v, front);
    return output(shade_seen(in.world, n, v, material(in.color), in.world, n));
}

struct GouraudOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) lit_front: vec3<f32>,
    @location(1) lit_back: vec3<f32>,
}

// Gouraud: the equation at each vertex, for either side (the fragment picks
// the side it sees; the back side's normal turned towards the eye),
// colours interpolated, like ShadingMode::Gouraud.
@vertex
fn vs_gouraud(in: VIn) -> GouraudOut {
    var out: GouraudOut;
    out.clip = g.mvp * vec4<f32>(in.position, 1.0);
    let world = (g.model * vec4<f32>(in.position, 1.0)).xyz;
    let n = world_normal(in.normal);
    let v = view_vector(world);
    let mat = material(in.color.rgb);
    out.lit_front = shade_unit(world, n, v, mat);
    out.lit_back = out.lit_front;
    if (TWO_SIDED) {
        out.lit_back = shade_unit(world, towards_eye(n, v), v, mat);
    }
    return out;
}

@fragment
fn fs_gouraud(in: GouraudOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if (front) {
        return output(in.lit_front);
    }
    return output(in.lit_back);
}

struct FlatOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) normal: vec3<f32>,
    @location(1) @interpolate(flat) point: vec3<f32>,
    @location(2) @interpolate(flat) color: vec3<f32>,
}

// Flat: the face's own normal at the face's point, like ShadingMode::Flat.
// The values are flat-interpolated, so they come from the triangle's first
// vertex, which is its own (GpuMesh::upload lays the vertices out so).
@vertex
fn vs_flat(in: FlatIn) -> FlatOut {
    var out: FlatOut;
    out.clip = g.mvp * vec4<f32>(in.position, 1.0);
    out.normal = in.normal;
    out.point = (g.model * vec4<f32>(in.flat_point, 1.0)).xyz;
    out.color = in.color.rgb;
    return out;
}

@fragment
fn fs_flat(in: FlatOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = world_normal(in.normal);
    let v = view_vector(in.point);
    if (TWO_SIDED && !front) {
        n = towards_eye(n, v);
    }
    return output(shade_unit(in.point, n, v, material(in.color)));
}

struct FlatShadowOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) normal: vec3<f32>,
    @location(1) @interpolate(flat) point: vec3<f32>,
    @location(2) @interpolate(flat) color: vec3<f32>,
    // The fragment's own world point, where visibility is looked up.
    @location(3) world: vec3<f32>,
}

// Flat with shadows: the face's terms at its point, each shadowed light's
// direct part scaled by its visibility at the fragment's own point with the
// face's normal (the rasterizer's eval_split for flat shading).
@vertex
fn vs_flat_shadowed(in: FlatIn) -> FlatShadowOut {
    var out: FlatShadowOut;
    out.clip = g.mvp * vec4<f32>(in.position, 1.0);
    out.normal = in.normal;
    out.point = (g.model * vec4<f32>(in.flat_point, 1.0)).xyz;
    out.color = in.color.rgb;
    out.world = (g.model * vec4<f32>(in.position, 1.0)).xyz;
    return out;
}

@fragment
fn fs_flat_shadowed(in: FlatShadowOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = world_normal(in.normal);
    let v = view_vector(in.point);
    if (TWO_SIDED && !front) {
        n = towards_eye(n, v);
    }
    return output(shade_seen(in.point, n, v, material(in.color), in.world, n));
}

// Points: each an instanced quad around its centre, a disc of pixel centres
// within the radius (and always the pixel the centre falls in), one colour:
// the equation at the point with its normal (flipped towards the eye when
// two-sided), or its colour unlit. Mirrors meshlight-raster's render_points.
struct PointIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
}

struct PointOut {
    @builtin(position) clip: vec4<f32>,
    // xy: the centre in target pixels; z: the radius in pixels
    @location(0) @interpolate(flat) centre: vec3<f32>,
    // The point in world space, its normal (world space, not normalised)
    // and colour: the fragment evaluates the equation once per covered
    // pixel, where the vertex shader would for all three corners.
    @location(1) @interpolate(flat) world: vec3<f32>,
    @location(2) @interpolate(flat) normal: vec3<f32>,
    @location(3) @interpolate(flat) color: vec3<f32>,
}

@vertex
fn vs_points(in: PointIn, @builtin(vertex_index) corner: u32) -> PointOut {
    var out: PointOut;
    let c = g.mvp * vec4<f32>(in.position, 1.0);
    var r = g.points.x;
    if (g.points.y != 0.0) {
        r = g.points.x * g.points.z * 0.5 * g.viewport.w / c.w;
    }
    let ndc = c.xy / c.w;
    out.centre = vec3<f32>(
        g.viewport.x + (ndc.x + 1.0) * 0.5 * g.viewport.z,
        g.viewport.y + (1.0 - ndc.y) * 0.5 * g.viewport.w,
        r,
    );
    // One triangle around the disc (its incircle has radius h), reaching at
    // least a pixel beyond the centre, so the pixel it falls in is drawn.
    let h = max(r, 1.0) + 0.5;
    var corners = array<vec2<f32>, 3>(
        vec2<f32>(0.0, 2.0), vec2<f32>(-1.7320508, -1.0), vec2<f32>(1.7320508, -1.0),
    );
    let k = corners[corner % 3u];
    let offset = vec2<f32>(k.x * h * 2.0 / g.viewport.z, k.y * h * 2.0 / g.viewport.w);
    out.clip = vec4<f32>(c.xy + offset * c.w, c.z, c.w);
    out.world = (g.model * vec4<f32>(in.position, 1.0)).xyz;
    out.normal = in.normal;
    out.color = in.color.rgb;
    return out;
}

@fragment
fn fs_points(in: PointOut) -> @location(0) vec4<f32> {
    let d = in.clip.xy - in.centre.xy;
    let own = all(floor(in.clip.xy) == floor(in.centre.xy));
    if (dot(d, d) > in.centre.z * in.centre.z && !own) {
        discard;
    }
    if (g.points.w == 0.0) {
        return output(clamp(material(in.color).diffuse, vec3<f32>(0.0), vec3<f32>(1.0)));
    }
    var n = world_normal(in.normal);
    let v = view_vector(in.world);
    if (TWO_SIDED && dot(n, v) < 0.0) {
        n = -n;
    }
    return output(shade_unit(in.world, n, v, material(in.color)));
}

// Textured entry points (TEXTURED pipelines): the uvs come from a second
// vertex buffer.
struct VInT {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) uv: vec2<f32>,
}

struct FlatInT {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) flat_point: vec3<f32>,
    @location(4) uv: vec2<f32>,
}

struct PhongTexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

@vertex
fn vs_phong_tex(in: VInT) -> PhongTexOut {
    var out: PhongTexOut;
    out.clip = g.mvp * vec4<f32>(in.position, 1.0);
    out.world = (g.model * vec4<f32>(in.position, 1.0)).xyz;
    out.normal = (g.normal_matrix * vec4<f32>(in.normal, 0.0)).xyz;
    out.uv = in.uv;
    return out;
}

@fragment
fn fs_phong_tex(in: PhongTexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let c = texel(in.uv);
    let v = view_vector(in.world);
    let n = phong_normal(in.normal, v, front);
    let t = sum_textured(in.world, n, v, in.world, n);
    return output(clamp(c * t.lit + t.rest, vec3<f32>(0.0), vec3<f32>(1.0)));
}

struct FlatTexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) normal: vec3<f32>,
    @location(1) @interpolate(flat) point: vec3<f32>,
    @location(2) world: vec3<f32>,
    @location(3) uv: vec2<f32>,
}

// Flat: the face's terms at its point, the texel per fragment, and (with
// shadows) each shadowed light's visibility at the fragment's own point.
@vertex
fn vs_flat_tex(in: FlatInT) -> FlatTexOut {
    var out: FlatTexOut;
    out.clip = g.mvp * vec4<f32>(in.position, 1.0);
    out.normal = in.normal;
    out.point = (g.model * vec4<f32>(in.flat_point, 1.0)).xyz;
    out.world = (g.model * vec4<f32>(in.position, 1.0)).xyz;
    out.uv = in.uv;
    return out;
}

@fragment
fn fs_flat_tex(in: FlatTexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let c = texel(in.uv);
    var n = world_normal(in.normal);
    let v = view_vector(in.point);
    if (TWO_SIDED && !front) {
        n = towards_eye(n, v);
    }
    let t = sum_textured(in.point, n, v, in.world, n);
    return output(clamp(c * t.lit + t.rest, vec3<f32>(0.0), vec3<f32>(1.0)));
}
