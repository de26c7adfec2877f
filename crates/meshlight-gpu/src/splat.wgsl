// 3D Gaussian splats as instanced quads, the reference forward pass's
// preprocess (meshlight_splat::project, project_one) in the vertex shader
// and its blend in the fragment shader: each instance is the splat
// order[instance] (nearest first), its quad the box where its alpha can
// reach 1/255 within the tiles of its 3-sigma square, blended front to
// back ("under": colour += c a T, T *= 1 - a, with T = 1 - dst alpha).

struct SplatView {
    // World to camera, its rows (x right, y down, z forward), w unused.
    row0: vec4<f32>,
    row1: vec4<f32>,
    row2: vec4<f32>,
    // t = R p + offset.xyz; offset.w is the near plane.
    offset: vec4<f32>,
    // focal.xy, center.xy
    focal_center: vec4<f32>,
    // tan of half the field of view (x, y), the target's size in pixels.
    tan_size: vec4<f32>,
    // The eye; w is 1 for an orthographic view.
    eye: vec4<f32>,
    // SH degree, coefficients a channel, u32s of SH a splat, unused.
    sh: vec4<u32>,
}

@group(0) @binding(0) var<uniform> view: SplatView;
// A splat: mean.xyz, opacity, then the 3-D covariance's xx xy xz yy yz zz,
// two unused: 12 floats.
@group(0) @binding(1) var<storage, read> splats: array<vec4<f32>>;
// Its SH coefficients as half floats, two a u32: channel c's coefficient j
// is half number c * k + j.
@group(0) @binding(2) var<storage, read> sh: array<u32>;
// The splats to draw, nearest first.
@group(0) @binding(3) var<storage, read> order: array<u32>;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    // The splat's centre in pixels (pixel centres are whole numbers).
    @location(0) @interpolate(flat) center: vec2<f32>,
    @location(1) @interpolate(flat) conic: vec3<f32>,
    @location(2) @interpolate(flat) color_opacity: vec4<f32>,
}

const SH_C0: f32 = 0.2820948;
const SH_C1: f32 = 0.48860252;

fn coefficient(base: u32, c: u32, j: u32) -> f32 {
    let n = c * view.sh.y + j;
    let pair = unpack2x16float(sh[base + n / 2u]);
    return select(pair.x, pair.y, (n & 1u) == 1u);
}

fn rgb(base: u32, j: u32) -> vec3<f32> {
    return vec3<f32>(coefficient(base, 0u, j), coefficient(base, 1u, j), coefficient(base, 2u, j));
}

// meshlight_splat::sh::color
fn sh_color(base: u32, dir: vec3<f32>) -> vec3<f32> {
    var c = SH_C0 * rgb(base, 0u);
    let degree = view.sh.x;
    if degree > 0u {
        let x = dir.x;
        let y = dir.y;
        let z = dir.z;
        c = c - SH_C1 * y * rgb(base, 1u) + SH_C1 * z * rgb(base, 2u) - SH_C1 * x * rgb(base, 3u);
        if degree > 1u {
            let xx = x * x;
            let yy = y * y;
            let zz = z * z;
            let xy = x * y;
            let yz = y * z;
            let xz = x * z;
            c = c + 1.0925485 * xy * rgb(base, 4u)
                - 1.0925485 * yz * rgb(base, 5u)
                + 0.31539157 * (2.0 * zz - xx - yy) * rgb(base, 6u)
                - 1.0925485 * xz * rgb(base, 7u)
                + 0.5462742 * (xx - yy) * rgb(base, 8u);
            if degree > 2u {
                c = c - 0.5900436 * y * (3.0 * xx - yy) * rgb(base, 9u)
                    + 2.8906114 * xy * z * rgb(base, 10u)
                    - 0.4570458 * y * (4.0 * zz - xx - yy) * rgb(base, 11u)
                    + 0.37317633 * z * (2.0 * zz - 3.0 * xx - 3.0 * yy) * rgb(base, 12u)
                    - 0.4570458 * x * (4.0 * zz - xx - yy) * rgb(base, 13u)
                    + 1.4453057 * z * (xx - yy) * rgb(base, 14u)
                    - 0.5900436 * x * (xx - 3.0 * yy) * rgb(base, 15u);
            }
        }
    }
    return max(c + vec3<f32>(0.5), vec3<f32>(0.0));
}

fn culled() -> VsOut {
    var out: VsOut;
    // Outside the clip volume: the quad is dropped.
    out.position = vec4<f32>(2.0, 2.0, 2.0, 1.0);
    out.center = vec2<f32>(0.0);
    out.conic = vec3<f32>(0.0);
    out.color_opacity = vec4<f32>(0.0);
    return out;
}

@vertex
fn vs_splat(@builtin(vertex_index) corner: u32, @builtin(instance_index) instance: u32) -> VsOut {
    let i = order[instance];
    let a = splats[3u * i];
    let ca = splats[3u * i + 1u];
    let cb = splats[3u * i + 2u];
    let mean = a.xyz;
    let opacity = a.w;
    let w0 = view.row0.xyz;
    let w1 = view.row1.xyz;
    let w2 = view.row2.xyz;
    let t = vec3<f32>(dot(w0, mean), dot(w1, mean), dot(w2, mean)) + view.offset.xyz;
    if !(t.z > view.offset.w) {
        return culled();
    }
    let sigma = mat3x3<f32>(
        vec3<f32>(ca.x, ca.y, ca.z),
        vec3<f32>(ca.y, ca.w, cb.x),
        vec3<f32>(ca.z, cb.x, cb.y),
    );
    let f = view.focal_center.xy;
    let ortho = view.eye.w > 0.5;
    var j0: vec3<f32>;
    var j1: vec3<f32>;
    if ortho {
        j0 = vec3<f32>(f.x, 0.0, 0.0);
        j1 = vec3<f32>(0.0, f.y, 0.0);
    } else {
        let lim = 1.3 * view.tan_size.xy;
        let tx = clamp(t.x / t.z, -lim.x, lim.x) * t.z;
        let ty = clamp(t.y / t.z, -lim.y, lim.y) * t.z;
        j0 = vec3<f32>(f.x / t.z, 0.0, -f.x * tx / (t.z * t.z));
        j1 = vec3<f32>(0.0, f.y / t.z, -f.y * ty / (t.z * t.z));
    }
    // T = J W: its rows are the Jacobian's rows times W (W's rows are w0..w2).
    let r0 = j0.x * w0 + j0.y * w1 + j0.z * w2;
    let r1 = j1.x * w0 + j1.y * w1 + j1.z * w2;
    let s0 = sigma * r0;
    let s1 = sigma * r1;
    let ca2 = dot(r0, s0) + 0.3;
    let cb2 = dot(r0, s1);
    let cc2 = dot(r1, s1) + 0.3;
    let det = ca2 * cc2 - cb2 * cb2;
    if det == 0.0 {
        return culled();
    }
    let conic = vec3<f32>(cc2 / det, -cb2 / det, ca2 / det);
    let mid = 0.5 * (ca2 + cc2);
    let spread = sqrt(max(mid * mid - det, 0.1));
    let radius = ceil(3.0 * sqrt(max(mid + spread, mid - spread)));
    var xy: vec2<f32>;
    if ortho {
        xy = view.focal_center.zw + f * t.xy;
    } else {
        xy = view.focal_center.zw + f * t.xy / t.z;
    }
    // The alpha box (meshlight_splat's alpha_box): where o exp(power) can
    // reach 1/255, a pixel wider each way.
    let q = 2.0 * log(255.0 * opacity);
    if !(q > 0.0) {
        return culled();
    }
    let idet = conic.x * conic.z - conic.y * conic.y;
    let e = vec2<f32>(sqrt(q * conic.z / idet), sqrt(q * conic.x / idet)) + vec2<f32>(1.0);
    var lo = ceil(xy - e);
    var hi = floor(xy + e) + vec2<f32>(1.0);
    // Within the 16-pixel tiles of the 3-sigma square (the reference's rect).
    let size = view.tan_size.zw;
    let tiles = ceil(size / 16.0);
    let tlo = clamp(floor((xy - vec2<f32>(radius)) / 16.0), vec2<f32>(0.0), tiles);
    let thi = clamp(floor((xy + vec2<f32>(radius + 15.0)) / 16.0), vec2<f32>(0.0), tiles);
    lo = max(lo, tlo * 16.0);
    hi = min(hi, thi * 16.0);
    if any(hi <= lo) {
        return culled();
    }
    // Corners 0..3 of a strip: (lo.x, lo.y), (hi.x, lo.y), (lo.x, hi.y), (hi.x, hi.y).
    let px = select(lo.x, hi.x, (corner & 1u) == 1u);
    let py = select(lo.y, hi.y, (corner & 2u) == 2u);
    let dir = normalize(mean - view.eye.xyz);
    let base = i * view.sh.z;
    var out: VsOut;
    out.position = vec4<f32>(2.0 * px / size.x - 1.0, 1.0 - 2.0 * py / size.y, 0.0, 1.0);
    out.center = xy;
    out.conic = conic;
    out.color_opacity = vec4<f32>(sh_color(base, dir), opacity);
    return out;
}

@fragment
fn fs_splat(in: VsOut) -> @location(0) vec4<f32> {
    // The pixel's own coordinates: its centre is at whole numbers.
    let d = in.center - (in.position.xy - vec2<f32>(0.5));
    let power = -0.5 * (in.conic.x * d.x * d.x + in.conic.z * d.y * d.y) - in.conic.y * d.x * d.y;
    if power > 0.0 {
        discard;
    }
    let alpha = min(0.99, in.color_opacity.w * exp(power));
    if alpha < 1.0 / 255.0 {
        discard;
    }
    return vec4<f32>(in.color_opacity.rgb * alpha, alpha);
}
