//! Textures from the command line (issue 39, item 2): an OBJ quad whose MTL
//! names a PNG of four coloured texels is drawn with the right colour in each
//! quarter, on the CPU and with --gpu; `--texture off` and a missing PNG draw
//! the material instead; `info` lists the texture; a glTF's texture reads the
//! same from a GLB and from a PNG beside a .gltf.

mod common;

use std::path::{Path, PathBuf};

use common::{mean_abs_diff, meshlight, read_png};

/// Writes an RGB PNG of `w` by `h` texels, rows from the top.
fn write_png(path: &Path, w: u32, h: u32, rgb: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(rgb).unwrap();
}

/// A quad facing +z with uvs over [0, 1], its MTL naming `tex.png`, and the
/// PNG: red and green on the top row, blue and white below.
fn textured_quad(dir: &Path) -> PathBuf {
    let obj = dir.join("quad.obj");
    std::fs::write(
        &obj,
        "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl tex\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("quad.mtl"),
        "newmtl tex\nKd 1 1 1\nmap_Kd -s 1 1 1 tex.png\n",
    )
    .unwrap();
    write_png(
        &dir.join("tex.png"),
        2,
        2,
        &[255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255],
    );
    obj
}

/// Renders `input` head on (orthographic, azimuth and elevation 0) at
/// 160x160; the image and stderr.
fn render(input: &Path, out: &Path, extra: &[&str]) -> ((u32, u32, Vec<u8>), String) {
    let mut args = vec![
        "render",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--size",
        "160x160",
        "--azimuth",
        "0",
        "--elevation",
        "0",
        "--projection",
        "orthographic",
    ];
    args.extend(extra);
    let r = meshlight(&args);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(r.status.success(), "{args:?}: {err}");
    (read_png(out), err)
}

fn pixel(img: &(u32, u32, Vec<u8>), x: u32, y: u32) -> [u8; 3] {
    let channels = img.2.len() / (img.0 * img.1) as usize;
    let at = (y * img.0 + x) as usize * channels;
    [img.2[at], img.2[at + 1], img.2[at + 2]]
}

/// The channel that is clearly the largest (0 red, 1 green, 2 blue), or 3
/// when none is (grey or white).
fn dominant(c: [u8; 3]) -> usize {
    let max = *c.iter().max().unwrap();
    let others = c
        .iter()
        .filter(|&&v| u16::from(v) + 60 > u16::from(max))
        .count();
    if others == 1 {
        c.iter().position(|&v| v == max).unwrap()
    } else {
        3
    }
}

#[test]
fn a_textured_obj_draws_its_texture_on_cpu_and_gpu() {
    let dir = tempfile::tempdir().unwrap();
    let obj = textured_quad(dir.path());
    let (cpu, err) = render(&obj, &dir.path().join("cpu.png"), &[]);
    assert!(!err.contains("texture"), "no note about the texture: {err}");
    // A quarter of the way in from each corner of the view's middle.
    let quarters = |img: &(u32, u32, Vec<u8>)| {
        [
            dominant(pixel(img, 60, 60)),
            dominant(pixel(img, 100, 60)),
            dominant(pixel(img, 60, 100)),
            dominant(pixel(img, 100, 100)),
        ]
    };
    assert_eq!(quarters(&cpu), [0, 1, 2, 3], "red, green / blue, white");
    let (gpu, _) = render(&obj, &dir.path().join("gpu.png"), &["--gpu"]);
    let mean = mean_abs_diff(&cpu.2, &gpu.2);
    assert!(mean <= 2.0, "--gpu differs by {mean}/255");
    // Off: the material (Kd 1 1 1) everywhere, one colour.
    let (off, _) = render(&obj, &dir.path().join("off.png"), &["--texture", "off"]);
    assert_eq!(quarters(&off), [3; 4]);
    assert_eq!(pixel(&off, 60, 60), pixel(&off, 100, 100));
    // A missing texture: a note naming it, and the material as with it off.
    std::fs::remove_file(dir.path().join("tex.png")).unwrap();
    let (missing, err) = render(&obj, &dir.path().join("missing.png"), &[]);
    assert!(
        err.contains("tex.png") && err.contains("without it"),
        "{err}"
    );
    assert!(missing.2 == off.2, "drawn without the texture");
}

#[test]
fn info_lists_the_textures_it_read() {
    let dir = tempfile::tempdir().unwrap();
    let obj = textured_quad(dir.path());
    let r = meshlight(&["info", "--json", obj.to_str().unwrap()]);
    assert!(r.status.success());
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let t = &j["mesh"]["textures"];
    assert_eq!(t.as_array().map(Vec::len), Some(1), "{t}");
    assert_eq!(t[0]["name"], "tex.png");
    assert_eq!(
        (t[0]["width"].as_u64(), t[0]["height"].as_u64()),
        (Some(2), Some(2))
    );
    let text = meshlight(&["info", obj.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("textures: tex.png (2 x 2)"));
}

#[test]
fn a_gltf_texture_reads_the_same_from_a_glb_and_beside_a_gltf() {
    let models =
        std::env::var("MESHLIGHT_ASSIMP").unwrap_or_else(|_| "/usr/share/assimp/models".into());
    let glb = Path::new(&models).join("glTF2/BoxTextured-glTF-Binary/BoxTextured.glb");
    let gltf = Path::new(&models).join("glTF2/BoxTextured-glTF/BoxTextured.gltf");
    assert!(
        glb.exists() && gltf.exists(),
        "assimp's test models (apt install assimp-testmodels; MESHLIGHT_ASSIMP)"
    );
    let dir = tempfile::tempdir().unwrap();
    let (a, _) = render(&glb, &dir.path().join("a.png"), &[]);
    let (b, _) = render(&gltf, &dir.path().join("b.png"), &[]);
    assert!(a.2 == b.2, "the embedded and the side PNG draw the same");
    let (off, _) = render(&glb, &dir.path().join("off.png"), &["--texture", "off"]);
    // The Cesium logo's blue and green against the grey of no texture.
    let channels = a.2.len() / (a.0 * a.1) as usize;
    let changed =
        a.2.chunks(channels)
            .zip(off.2.chunks(channels))
            .filter(|(p, q)| (0..3).any(|k| p[k].abs_diff(q[k]) > 30))
            .count();
    assert!(changed > 3000, "the texture shows: {changed} pixels differ");
}

#[test]
fn an_obj_converted_to_ply_keeps_its_texture() {
    let dir = tempfile::tempdir().unwrap();
    let obj = textured_quad(dir.path());
    let ply = dir.path().join("quad.ply");
    let r = meshlight(&["convert", obj.to_str().unwrap(), ply.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = meshlight(&["info", ply.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(out.contains("TextureFile tex.png"), "{out}");
    assert!(out.contains("textures: tex.png (2 x 2)"), "{out}");
    let (a, _) = render(&obj, &dir.path().join("obj.png"), &[]);
    let (b, _) = render(&ply, &dir.path().join("ply.png"), &[]);
    assert!(a.2 == b.2, "the PLY draws as the OBJ, texture and all");
}

/// Mean absolute difference of two renders, per channel, over RGB.
fn rgb_diff(a: &(u32, u32, Vec<u8>), b: &(u32, u32, Vec<u8>)) -> f64 {
    assert_eq!((a.0, a.1), (b.0, b.1));
    let (ca, cb) = (
        a.2.len() / (a.0 * a.1) as usize,
        b.2.len() / (b.0 * b.1) as usize,
    );
    let rgb =
        |img: &[u8], c: usize| -> Vec<u8> { img.chunks(c).flat_map(|p| p[..3].to_vec()).collect() };
    mean_abs_diff(&rgb(&a.2, ca), &rgb(&b.2, cb))
}

#[test]
fn textured_models_converted_to_obj_keep_their_textures() {
    let dir = tempfile::tempdir().unwrap();
    let obj = textured_quad(dir.path());
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // OBJ to OBJ, into another folder: the image goes beside the new file.
    let again = out.join("again.obj");
    let r = meshlight(&["convert", obj.to_str().unwrap(), again.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("again_texture0.png"), "{err}");
    let mtl = std::fs::read_to_string(out.join("again.mtl")).unwrap();
    assert!(mtl.contains("map_Kd again_texture0.png"), "{mtl}");
    let (a, _) = render(&obj, &dir.path().join("a.png"), &[]);
    let (b, _) = render(&again, &dir.path().join("b.png"), &[]);
    assert!(a.2 == b.2, "the written OBJ draws as the first");
    // PLY with a TextureFile to OBJ.
    let ply = dir.path().join("quad.ply");
    assert!(
        meshlight(&["convert", obj.to_str().unwrap(), ply.to_str().unwrap()])
            .status
            .success()
    );
    let from_ply = out.join("from_ply.obj");
    let r = meshlight(&["convert", ply.to_str().unwrap(), from_ply.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (c, _) = render(&from_ply, &dir.path().join("c.png"), &[]);
    assert!(a.2 == c.2, "the OBJ from the PLY draws as the first");
    // A GLB (its image's v = 0 at the top, OBJ's at the bottom: the PNG is
    // written flipped) draws the same as an OBJ.
    let models =
        std::env::var("MESHLIGHT_ASSIMP").unwrap_or_else(|_| "/usr/share/assimp/models".into());
    let glb = Path::new(&models).join("glTF2/BoxTextured-glTF-Binary/BoxTextured.glb");
    assert!(glb.exists(), "assimp's test models (MESHLIGHT_ASSIMP)");
    let box_obj = out.join("box.obj");
    let r = meshlight(&["convert", glb.to_str().unwrap(), box_obj.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let view = ["--up", "y"];
    let ((w, h, g), _) = render(&glb, &dir.path().join("g.png"), &view);
    let (o, _) = render(&box_obj, &dir.path().join("o.png"), &view);
    let (off, _) = render(
        &glb,
        &dir.path().join("off.png"),
        &[&view[..], &["--texture", "off"]].concat(),
    );
    let d = rgb_diff(&(w, h, g.clone()), &o);
    let textured = rgb_diff(&(w, h, g), &off);
    assert!(textured > 10.0, "the texture shows ({textured:.2})");
    assert!(d < 1.0, "the OBJ draws as the GLB: mean {d:.3} per channel");
    // Never over an input's own texture: `q.obj` beside the input would
    // write `q_texture0.png`, which the input uses.
    std::fs::write(
        dir.path().join("quad.mtl"),
        "newmtl tex\nKd 1 1 1\nmap_Kd q_texture0.png\n",
    )
    .unwrap();
    std::fs::copy(
        dir.path().join("tex.png"),
        dir.path().join("q_texture0.png"),
    )
    .unwrap();
    let before = std::fs::read(dir.path().join("q_texture0.png")).unwrap();
    let q = dir.path().join("q.obj");
    let r = meshlight(&["convert", obj.to_str().unwrap(), q.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("refusing to overwrite"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.path().join("q_texture0.png")).unwrap(),
        before
    );
    assert!(!q.exists(), "nothing written on failure");
}
