// The depth pass of a shadow map face: the casters' positions taken to the
// light's clip space (object -> world -> light, one matrix computed on the
// CPU), depth only, as meshlight-raster's visibility pass draws the map.

@group(0) @binding(0) var<uniform> light_mvp: mat4x4<f32>;

@vertex
fn vs_depth(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return light_mvp * vec4<f32>(position, 1.0);
}
