//! One input through the whole pipeline, as a user's file goes through
//! `info`, `render` and `convert`: bytes -> read -> prepare (orientation, normals
//! at a crease angle and weighting chosen by the bytes) -> render at 32x24
//! -> info's analysis -> convert, written and read back. Any error is a fine answer; a panic
//! is a bug. Shared by the cargo-fuzz target (`fuzz/fuzz_targets/pipeline.rs`)
//! and the fixed-count run in CI (`tests/fuzz_pipeline.rs`).

use meshlight_pipeline::{
    MeshArgs, NormalsChoice, Timings, convert, prepare, read_poly, render_frame,
};
use meshlight_ply::{Format, ReadOptions};
use meshlight_scene::{OrientKind, PrimitiveKind, Scene, ShadingKind, WeightingKind};

/// The knobs a case turns, from a hash of its bytes (so every input picks
/// its own, and the fuzzer can reach each by changing the bytes).
fn knobs(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Runs one input through every stage. Panics only where meshlight does.
pub fn run(bytes: &[u8]) {
    let k = knobs(bytes);
    let bits = |shift: u32, n: u64| (k >> shift) % n;
    let weighting = [
        WeightingKind::Area,
        WeightingKind::Angle,
        WeightingKind::Uniform,
    ][bits(0, 3) as usize];
    let crease = [0.0, 1.0, 30.0, 89.5, 180.0][bits(2, 5) as usize];
    let mut scene = Scene::default();
    scene.render.width = 32;
    scene.render.height = 24;
    scene.render.shading =
        [ShadingKind::Flat, ShadingKind::Gouraud, ShadingKind::Phong][bits(5, 3) as usize];
    scene.render.primitive = [
        PrimitiveKind::Auto,
        PrimitiveKind::Auto,
        PrimitiveKind::Points,
    ][bits(7, 3) as usize];
    scene.render.samples = [1, 2, 4][bits(9, 3) as usize];
    scene.render.ground = bits(11, 4) == 0;
    scene.normals.recompute = bits(13, 2) == 0;
    scene.normals.weighting = weighting;
    scene.normals.crease = crease;
    scene.normals.orient = if bits(14, 4) == 0 {
        OrientKind::Keep
    } else {
        OrientKind::Auto
    };
    if bits(16, 4) == 0 {
        let mut lights = scene.light_sections();
        for l in &mut lights {
            l.shadows = true;
        }
        scene.lights = Some(lights);
        scene.render.shadow_map_size = 64;
    }
    let opts = ReadOptions::new();
    if let Ok((poly, _, _)) = read_poly(bytes, &opts)
        && let Ok(prepared) = prepare(poly, &scene, &mut Timings::new())
    {
        let _ = render_frame(
            &prepared,
            &scene,
            scene.camera.azimuth + bits(18, 360) as f32,
        );
    }
    let Ok((header, ply, rest, _)) = meshlight_ply::read_mesh_with_rest(bytes, &opts) else {
        return;
    };
    // What `info` says of the surface.
    let _ = meshlight_pipeline::analyse(ply.clone());
    let normals = match bits(27, 5) {
        0 => NormalsChoice::Keep,
        1 => NormalsChoice::Flat,
        2 => NormalsChoice::None,
        3 => NormalsChoice::AsIs,
        _ => NormalsChoice::Smooth,
    };
    let args = MeshArgs {
        triangulate: bits(30, 2) == 0,
        normals,
        weighting: meshlight_pipeline::weighting(weighting),
        crease: (bits(32, 2) == 0).then_some(crease),
        orient: bits(36, 2) == 0,
    };
    if let Ok((data, _)) = convert(ply, &header, rest, args, &mut Timings::new()) {
        // What convert writes, meshlight reads back. (The writer may refuse
        // a name the reader let through, such as one holding a form feed:
        // that is an error for the user, not a panic.)
        let mut out = Vec::new();
        let format = [
            Format::Ascii,
            Format::BinaryLittleEndian,
            Format::BinaryBigEndian,
        ][bits(38, 3) as usize];
        if meshlight_ply::write(&data, format, &mut out).is_ok() {
            meshlight_ply::read(&out, &opts).expect("convert's output reads back");
        }
    }
}
