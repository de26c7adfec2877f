//! The glTF reader on documents written here: node transforms, winding
//! under a mirror, materials, colours, and every refusal the issue names.
//! Expected positions are worked out by hand from the transforms.

use base64::Engine as _;
use meshlight_formats::{Error, Format, Loaded, detect, no_side_files, read_mesh};
use meshlight_ply::{Faces, ReadOptions};

/// A buffer of three positions (a right triangle in z = 0) and the indices
/// 0 1 2, as bytes: 36 bytes of floats, then 6 of u16 (padded to 44).
fn triangle_buffer() -> Vec<u8> {
    let mut b = Vec::new();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        b.extend(v.to_le_bytes());
    }
    for i in [0u16, 1, 2] {
        b.extend(i.to_le_bytes());
    }
    b.extend([0u8; 2]);
    b
}

/// A glTF document with one triangle mesh, `nodes` and `extra` keys, its
/// buffer at `uri`.
fn document(uri: &str, nodes: &str, scene_nodes: &str, extra: &str) -> String {
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": {scene_nodes}}}],
  "nodes": {nodes},
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}}],
  "materials": [{{"name": "red", "pbrMetallicRoughness": {{"baseColorFactor": [1, 0, 0, 1]}}}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 36, "byteLength": 6}}
  ],
  "buffers": [{{"byteLength": 44, "uri": "{uri}"}}]{extra}
}}"#
    )
}

fn data_uri() -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(triangle_buffer())
    )
}

fn read(text: &str) -> Result<Loaded, Error> {
    read_mesh(
        text.as_bytes(),
        Some("t.gltf"),
        &no_side_files,
        &ReadOptions::new(),
    )
}

fn message(r: Result<Loaded, Error>) -> String {
    match r {
        Ok(_) => panic!("read, and it should not be"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn node_transforms_are_applied_parent_first() {
    // Node 0 moves by (10, 0, 0) and scales by 2; its child 1 turns 90
    // degrees about z (the quaternion (0, 0, sin 45, cos 45)) and holds the
    // mesh. A corner (1, 0, 0) turns to (0, 1, 0), scales to (0, 2, 0) and
    // moves to (10, 2, 0); (0, 1, 0) goes to (-1, 0, 0), then (-2, 0, 0),
    // then (8, 0, 0).
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let nodes = format!(
        r#"[{{"translation": [10, 0, 0], "scale": [2, 2, 2], "children": [1]}}, {{"rotation": [0, 0, {h}, {h}], "mesh": 0}}]"#
    );
    let text = document(&data_uri(), &nodes, "[0]", "");
    assert_eq!(detect(text.as_bytes(), None), Format::Gltf);
    let l = read(&text).expect("gltf");
    let p = &l.mesh.positions;
    let near = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    assert!(near(p[0], [10.0, 0.0, 0.0]), "{p:?}");
    assert!(near(p[1], [10.0, 2.0, 0.0]), "{p:?}");
    assert!(near(p[2], [8.0, 0.0, 0.0]), "{p:?}");
    assert_eq!(
        l.mesh.faces,
        Faces::Triangles {
            indices: vec![0, 1, 2]
        }
    );
    // The material's baseColorFactor colours the face.
    assert_eq!(l.mesh.face_colors.as_deref(), Some(&[[255, 0, 0, 255]][..]));
    assert!(
        l.details
            .iter()
            .any(|(k, v)| k == "scene" && v.contains("2 node instances"))
    );
}

#[test]
fn a_mirroring_node_turns_the_winding() {
    let nodes = r#"[{"scale": [-1, 1, 1], "mesh": 0}, {"mesh": 0, "translation": [0, 0, 5]}]"#;
    let l = read(&document(&data_uri(), nodes, "[0, 1]", "")).expect("gltf");
    // The mirrored copy is wound 0 2 1, so it still faces the same way as
    // its surface; the plain copy keeps 0 1 2.
    assert_eq!(
        l.mesh.faces,
        Faces::Triangles {
            indices: vec![0, 2, 1, 3, 4, 5]
        }
    );
    assert_eq!(l.mesh.positions[1], [-1.0, 0.0, 0.0]);
    assert_eq!(l.mesh.positions[4], [1.0, 0.0, 5.0]);
}

#[test]
fn glb_container_with_its_binary_chunk() {
    let json = document("", r#"[{"mesh": 0}]"#, "[0]", "").replace(r#", "uri": """#, "");
    let mut json = json.into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = triangle_buffer();
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend((json.len() as u32).to_le_bytes());
    glb.extend(b"JSON");
    glb.extend(&json);
    glb.extend((bin.len() as u32).to_le_bytes());
    glb.extend(b"BIN\0");
    glb.extend(&bin);
    assert_eq!(
        detect(&glb, Some("x.ply")),
        Format::Gltf,
        "the magic over the name"
    );
    let l = read_mesh(&glb, Some("t.glb"), &no_side_files, &ReadOptions::new()).expect("glb");
    assert_eq!(
        l.mesh.positions,
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    );
}

#[test]
fn the_bin_is_read_beside_the_model_and_its_absence_named() {
    let dir = tempfile_dir();
    std::fs::write(dir.join("tri.bin"), triangle_buffer()).unwrap();
    let text = document("tri.bin", r#"[{"mesh": 0}]"#, "[0]", "");
    let model = dir.join("m.gltf");
    std::fs::write(&model, &text).unwrap();
    let side = meshlight_formats::beside(&model);
    let l = read_mesh(text.as_bytes(), Some("m.gltf"), &side, &ReadOptions::new()).expect("beside");
    assert_eq!(l.mesh.faces.len(), 1);
    std::fs::remove_file(dir.join("tri.bin")).unwrap();
    let e = read_mesh(text.as_bytes(), Some("m.gltf"), &side, &ReadOptions::new())
        .expect_err("missing");
    let e = e.to_string();
    assert!(
        e.contains("m.gltf") && e.contains("buffer 0: tri.bin cannot be read"),
        "{e}"
    );
}

fn tempfile_dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("meshlight-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn refusals_name_what_is_wrong() {
    let one = r#"[{"mesh": 0}]"#;
    let e = message(read(&document(
        "data:application/octet-stream;base64,@@@@",
        one,
        "[0]",
        "",
    )));
    assert!(e.contains("bad base64"), "{e}");
    let e = message(read(&document(
        &data_uri(),
        r#"[{"children": [1]}, {"children": [0], "mesh": 0}]"#,
        "[0]",
        "",
    )));
    assert!(e.contains("cycle"), "{e}");
    let e = message(read(&document(
        &data_uri(),
        r#"[{"children": [7]}]"#,
        "[0]",
        "",
    )));
    assert!(
        e.contains("nodes[0].children[0]") && e.contains("Index out of bounds"),
        "a dangling child: {e}"
    );
    let draco = r#", "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"]"#;
    let e = message(read(&document(&data_uri(), one, "[0]", draco)));
    assert!(e.contains("KHR_draco_mesh_compression"), "{e}");
    // A required extension that only changes the look is drawn without it.
    let unlit = r#", "extensionsUsed": ["KHR_materials_unlit"], "extensionsRequired": ["KHR_materials_unlit"]"#;
    let l = read(&document(&data_uri(), one, "[0]", unlit)).expect("unlit");
    assert!(
        l.left_out[0].contains("KHR_materials_unlit"),
        "{:?}",
        l.left_out
    );
    assert_eq!(l.left_out.len(), 1, "said once: {:?}", l.left_out);
    // One that is used and not required is said too: a texture transform
    // ignored moves the texture.
    let transform = r#", "extensionsUsed": ["KHR_texture_transform"]"#;
    let l = read(&document(&data_uri(), one, "[0]", transform)).expect("transform");
    assert!(
        l.left_out
            .iter()
            .any(|n| n == "it uses KHR_texture_transform, which is not drawn"),
        "{:?}",
        l.left_out
    );
    // A buffer shorter than it declares.
    let short = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&triangle_buffer()[..30])
    );
    let e = message(read(&document(&short, one, "[0]", "")));
    assert!(e.contains("declares 44 bytes and has 30"), "{e}");
    let e = message(read(
        &document(&data_uri(), one, "[0]", "").replace("\"2.0\"", "\"1.0\""),
    ));
    assert!(e.contains("only glTF 2.0"), "{e}");
}

#[test]
fn animations_skins_and_cameras_are_noted() {
    let cams =
        r#", "cameras": [{"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.1}}]"#;
    let l = read(&document(&data_uri(), r#"[{"mesh": 0}]"#, "[0]", cams)).expect("gltf");
    assert!(
        l.left_out.iter().any(|n| n == "left out: 1 cameras"),
        "{:?}",
        l.left_out
    );
    // Strict mode refuses a file's defects, not what it holds beyond a mesh.
    let text = document(&data_uri(), r#"[{"mesh": 0}]"#, "[0]", cams);
    assert!(
        read_mesh(
            text.as_bytes(),
            Some("t.gltf"),
            &no_side_files,
            &ReadOptions::new().with_strict(true)
        )
        .is_ok()
    );
}

#[test]
fn strided_positions_byte_indices_and_colours_on_one_primitive_of_two() {
    // Positions interleaved with 4 bytes of padding (byteStride 16: not
    // packed, so read element by element), u8 indices (widened), and
    // COLOR_0 on the first primitive only: the second's vertices take its
    // material's colour (green), the first's COLOR_0 times white.
    let mut b = Vec::new();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for v in p {
            b.extend(v.to_le_bytes());
        }
        b.extend([0u8; 4]);
    }
    b.extend([0u8, 1, 2, 0]); // indices at 48, padded
    for c in [[1f32, 0., 0., 1.], [0., 0., 1., 1.], [1., 1., 1., 1.]] {
        for v in c {
            b.extend(v.to_le_bytes());
        }
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&b)
    );
    let text = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [
    {{"attributes": {{"POSITION": 0, "COLOR_0": 2}}, "indices": 1}},
    {{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}
  ]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0, 1, 0, 1]}}}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5121, "count": 3, "type": "SCALAR"}},
    {{"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC4"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48, "byteStride": 16}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 3}},
    {{"buffer": 0, "byteOffset": 52, "byteLength": 48}}
  ],
  "buffers": [{{"byteLength": {}, "uri": "{uri}"}}]
}}"#,
        b.len()
    );
    let l = read(&text).expect("gltf");
    assert_eq!(
        l.mesh.positions,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0]
        ]
    );
    assert_eq!(
        l.mesh.faces,
        Faces::Triangles {
            indices: vec![0, 1, 2, 3, 4, 5]
        }
    );
    assert_eq!(
        l.mesh.colors.as_deref(),
        Some(
            &[
                [255, 0, 0, 255],
                [0, 0, 255, 255],
                [255, 255, 255, 255],
                [0, 255, 0, 255],
                [0, 255, 0, 255],
                [0, 255, 0, 255]
            ][..]
        )
    );
    assert_eq!(l.mesh.face_colors, None, "vertex colours carry the factor");
}

/// What the gltf crate (1.4.1) would panic on is refused first, by name
/// (each found by `fuzz_readers.rs`; the inputs are kept in
/// `tests/fuzz_regressions/`).
#[test]
fn inputs_that_panic_the_gltf_crate_are_refused_by_name() {
    let one = r#"[{"mesh": 0}]"#;
    let good = document(&data_uri(), one, "[0]", "");
    assert!(read(&good).is_ok());
    let cases = [
        (
            good.replace(r#""POSITION": 0"#, r#""POSITION": 7"#),
            "mesh 0 primitive 0 uses accessor 7, of 2 accessors",
        ),
        (
            good.replace(r#""componentType": 5126"#, r#""componentType": 5121"#),
            "holds Vec3 of U8, which glTF does not allow there",
        ),
        (
            good.replace(
                r#""byteOffset": 0, "byteLength": 36}"#,
                r#""byteOffset": 0, "byteLength": 36, "byteStride": 8}"#,
            ),
            "elements of 12 bytes in a buffer view whose stride is 8",
        ),
        (
            good.replace(r#""count": 3, "type": "SCALAR""#, r#""count": 0, "type": "SCALAR""#),
            "accessor 1 has no elements",
        ),
        (
            good.replace(
                r#""POSITION": 0}"#,
                r#""POSITION": 0, "TEXCOORD_0": 2}"#,
            )
            .replace(
                r#""type": "SCALAR"}"#,
                r#""type": "SCALAR"}, {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC2"}"#,
            ),
            "its TexCoords(0) accessor 2 has 2 elements, its POSITION 3",
        ),
        (
            good.replace(
                r#""buffers""#,
                r#""images": [{"bufferView": 9}], "buffers""#,
            ),
            "image 0 uses buffer view 9, of 2 buffer views",
        ),
        (
            good.replace(r#""buffers""#, r#""images": [{}], "buffers""#),
            "image 0 has neither a buffer view nor a URI",
        ),
    ];
    for (text, want) in cases {
        assert_ne!(text, good, "the case changed the document: {want}");
        let e = message(read(&text));
        assert!(e.contains(want), "{e}\nwanted: {want}");
    }
    // A GLB header that declares fewer bytes than itself.
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(4u32.to_le_bytes());
    glb.extend([0u8; 8]);
    let e = message(read_mesh(
        &glb,
        Some("t.glb"),
        &no_side_files,
        &ReadOptions::new(),
    ));
    assert!(
        e.contains("declares 4 bytes, fewer than the header's own 12"),
        "{e}"
    );
}
