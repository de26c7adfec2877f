// Eye-dome lighting over points drawn into an offscreen colour and depth
// target. Mirrors meshlight-raster's `edl` module: the same eight offsets
// (computed there), the same depth conversion, the same sum and shade.

struct EdlGlobals {
    // The eight neighbour offsets in samples, two per vec4.
    offsets: array<vec4<i32>, 4>,
    // P22, P32, P23, P33 of the projection (depth buffer -> view depth).
    terms: vec4<f32>,
    // x: 300 * strength; y: 1/gamma; z: 1 when the shader applies gamma.
    params: vec4<f32>,
    // The viewport in target pixels: x, y, width, height.
    viewport: vec4<f32>,
}

@group(0) @binding(0) var<uniform> e: EdlGlobals;
@group(0) @binding(1) var color_in: texture_2d<f32>;
// The depth buffer, bound as an unfilterable float texture (naga's GLSL
// makes a depth texture binding a shadow sampler, which cannot be read
// plainly), and read through a nearest sampler at texel centres: WebGL2
// treats a float depth texture read without one as incomplete, and every
// read gives 0.
@group(0) @binding(2) var depth_in: texture_2d<f32>;
@group(0) @binding(3) var depth_sampler: sampler;

fn depth_at(p: vec2<i32>) -> f32 {
    let size = vec2<f32>(textureDimensions(depth_in));
    return textureSampleLevel(depth_in, depth_sampler, (vec2<f32>(p) + 0.5) / size, 0.0).r;
}

@vertex
fn vs_edl(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle over the whole target.
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

// meshlight_raster::edl::log_depth
fn log_depth(z: f32) -> f32 {
    let t = e.terms;
    let zv = (t.y - z * t.w) / (z * t.z - t.x);
    return log2(max(-zv, 1.17549435e-38));
}

fn neighbour(k: u32) -> vec2<i32> {
    let v = e.offsets[k / 2u];
    if (k % 2u == 0u) {
        return v.xy;
    }
    return v.zw;
}

struct EdlOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_edl(@builtin(position) pos: vec4<f32>) -> EdlOut {
    let p = vec2<i32>(floor(pos.xy));
    var c = textureLoad(color_in, p, 0).rgb;
    let z = depth_at(p);
    var out: EdlOut;
    out.depth = z;
    if (z < 1.0) {
        let centre = log_depth(z);
        let lo = vec2<i32>(floor(e.viewport.xy));
        let hi = lo + vec2<i32>(floor(e.viewport.zw));
        var sum = 0.0;
        for (var k = 0u; k < 8u; k = k + 1u) {
            let q = p + neighbour(k);
            if (all(q >= lo) && all(q < hi)) {
                let zq = depth_at(q);
                if (zq < 1.0) {
                    sum = sum + max(0.0, centre - log_depth(zq));
                }
            }
        }
        c = c * exp(-e.params.x * sum / 8.0);
    }
    if (e.params.z != 0.0) {
        c = pow(c, vec3<f32>(e.params.y));
    }
    out.color = vec4<f32>(c, 1.0);
    return out;
}
