// Lines drawn over the mesh: the wireframe (`vs_wire`, model space, one
// colour) and coloured segments (`vs_lines`, world space): normals, light
// gizmos, the inspector's vectors. Not lit; the colour is written as given.

struct OverlayGlobals {
    mvp: mat4x4<f32>,
    color: vec4<f32>,
    // x: how far towards the eye to pull the depth (NDC units), so lines on
    // the surface win the depth test against it. y: 1 to clamp the depth
    // into the view volume (lines drawn on top are not cut by the near and
    // far planes, which hug the mesh).
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: OverlayGlobals;

struct LineOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
};

fn place(p: vec3<f32>) -> vec4<f32> {
    var c = g.mvp * vec4<f32>(p, 1.0);
    c.z = c.z - g.params.x * c.w;
    if g.params.y > 0.5 && c.w > 0.0 {
        c.z = clamp(c.z, 0.0, c.w);
    }
    return c;
}

@vertex
fn vs_wire(@location(0) p: vec3<f32>) -> LineOut {
    var out: LineOut;
    out.position = place(p);
    out.color = g.color;
    return out;
}

@vertex
fn vs_lines(@location(0) p: vec3<f32>, @location(1) color: vec4<f32>) -> LineOut {
    var out: LineOut;
    out.position = place(p);
    out.color = color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return in.color;
}
