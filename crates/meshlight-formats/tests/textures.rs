//! Texture sources by value: which image each face gets, from OBJ
//! materials, a glTF's base colour texture, and PLY's TextureFile comments
//! with per-vertex uvs or MeshLab's per-face `texcoord` lists (with
//! `texnumber`); the side files are served from memory.

use std::collections::HashMap;

use meshlight_formats::{Loaded, read_mesh};
use meshlight_mesh::PolyMesh;
use meshlight_ply::{ReadOptions, Textures};

/// A PNG of `w` by `h` texels of one colour.
fn png(w: u32, h: u32, rgba: [u8; 4]) -> Vec<u8> {
    let img = image::RgbaImage::from_pixel(w, h, image::Rgba(rgba));
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

fn read(bytes: &[u8], name: &str, files: &HashMap<&str, Vec<u8>>) -> Loaded {
    let side = |n: &str| {
        files
            .get(n)
            .cloned()
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "not here"))
    };
    read_mesh(bytes, Some(name), &side, &ReadOptions::new()).unwrap()
}

#[test]
fn obj_faces_take_their_materials_textures() {
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
               usemtl red\nf 1/1 2/2 3/3\nusemtl plain\nf 1/1 3/3 4/4\nusemtl blue\nf 2/2 3/3 4/4\n\
               usemtl red\nf 1/1 2/2 4/4\nusemtl lost\nf 1/1 2/2 3/3\n";
    let mtl = "newmtl red\nmap_Kd r.png\nnewmtl plain\nKd 0 1 0\nnewmtl blue\nmap_Kd -bm 0.5 b.png\n\
               newmtl lost\nmap_Kd gone.png\n";
    let files = HashMap::from([
        ("m.mtl", mtl.as_bytes().to_vec()),
        ("r.png", png(2, 1, [255, 0, 0, 255])),
        ("b.png", png(1, 3, [0, 0, 255, 255])),
    ]);
    let l = read(obj.as_bytes(), "m.obj", &files);
    let t = &l.mesh.textures;
    let sizes: Vec<(String, u32, u32)> = t
        .images
        .iter()
        .map(|i| (i.name.clone(), i.width, i.height))
        .collect();
    assert_eq!(
        sizes,
        vec![("r.png".into(), 2, 1), ("b.png".into(), 1, 3)],
        "each file read once, in the order of first use"
    );
    assert!(t.images.iter().all(|i| i.v_up), "OBJ's v runs up the image");
    let n = Textures::NONE;
    assert_eq!(t.per_face.as_deref(), Some(&[0, n, 1, 0, n][..]));
    assert!(
        l.notes.iter().any(|m| m.contains("gone.png")),
        "a missing texture is a note: {:?}",
        l.notes
    );
}

#[test]
fn a_gltf_base_colour_texture_from_a_data_uri() {
    use base64::Engine as _;
    let b64 = |b: &[u8]| base64::engine::general_purpose::STANDARD.encode(b);
    let mut buf: Vec<u8> = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        buf.extend(v.to_le_bytes());
    }
    for v in [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0] {
        buf.extend(v.to_le_bytes());
    }
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": format!("data:image/png;base64,{}", b64(&png(4, 2, [9, 8, 7, 255])))}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 24}],
        "buffers": [{"byteLength": buf.len(), "uri": format!("data:application/octet-stream;base64,{}", b64(&buf))}]
    });
    let l = read(doc.to_string().as_bytes(), "t.gltf", &HashMap::new());
    let t = &l.mesh.textures;
    assert_eq!(t.images.len(), 1);
    let i = &t.images[0];
    assert_eq!(
        (i.width, i.height, i.v_up),
        (4, 2, false),
        "glTF's v runs down"
    );
    assert_eq!(&i.rgba[..4], &[9, 8, 7, 255]);
    assert_eq!(t.per_face.as_deref(), Some(&[0][..]));
    assert_eq!(
        l.mesh.uvs.as_deref(),
        Some(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]][..])
    );
}

#[test]
fn ply_texcoord_lists_split_vertices_and_texnumber_picks_the_file() {
    // Two triangles sharing the edge 0-2; vertex 0 has the same uv in both,
    // vertex 2 two different ones, so it is copied once. The faces use the
    // second and the first file.
    let ply = "ply\nformat ascii 1.0\ncomment TextureFile a.png\ncomment TextureFile b.png\n\
               element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
               element face 2\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n\
               property int texnumber\nend_header\n\
               0 0 0\n1 0 0\n1 1 0\n0 1 0\n\
               3 0 1 2 6 0 0 1 0 1 1 1\n\
               3 0 2 3 6 0 0 0.5 0.5 0 1 0\n";
    let files = HashMap::from([
        ("a.png", png(1, 1, [255, 0, 0, 255])),
        ("b.png", png(1, 1, [0, 255, 0, 255])),
    ]);
    let l = read(ply.as_bytes(), "m.ply", &files);
    let t = &l.mesh.textures;
    assert_eq!(t.images.len(), 2);
    // Both files are used: the first read is texnumber 0's.
    assert_eq!(t.images[0].name, "a.png");
    assert_eq!(t.per_face.as_deref(), Some(&[1, 0][..]));
    let poly = PolyMesh::from_ply(l.mesh).unwrap();
    assert_eq!(
        poly.positions().len(),
        5,
        "vertex 2 copied for its second uv"
    );
    assert_eq!(poly.positions()[4], poly.positions()[2]);
    let uvs = poly.attributes.uvs.as_ref().unwrap();
    let at = |f: usize| -> Vec<[f32; 2]> {
        poly.face(f)
            .iter()
            .map(|&v| uvs[v as usize].to_array())
            .collect()
    };
    assert_eq!(at(0), vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    assert_eq!(at(1), vec![[0.0, 0.0], [0.5, 0.5], [0.0, 1.0]]);
    assert_eq!(poly.textures.per_face.as_deref(), Some(&[1, 0][..]));
}

#[test]
fn ply_texcoord_lists_of_the_wrong_length_are_left_out_with_a_note() {
    let ply = "ply\nformat ascii 1.0\ncomment TextureFile a.png\n\
               element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
               element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n\
               end_header\n0 0 0\n1 0 0\n1 1 0\n3 0 1 2 4 0 0 1 0\n";
    let files = HashMap::from([("a.png", png(1, 1, [255, 0, 0, 255]))]);
    let l = read(ply.as_bytes(), "m.ply", &files);
    assert!(l.mesh.textures.is_empty());
    assert!(
        l.left_out
            .iter()
            .any(|m| m.contains("face 0 has 3 corners and 4 texcoord values")),
        "{:?}",
        l.left_out
    );
}

/// The side files a model names, without reading it whole (what a page
/// that opened a model by URL fetches first).
#[test]
fn side_names_lists_what_each_format_names() {
    use meshlight_formats::side_names;
    let obj = b"# mtllib not.mtl\n  mtllib a.mtl\nv 0 0 0\nmtllib b c.mtl # two words\nmtllib a.mtl\nusemtl x\n";
    assert_eq!(side_names(obj, Some("m.obj")), ["a.mtl", "b c.mtl"]);
    let mtl = b"newmtl x\nKd 1 1 1\nmap_Kd -s 1 1 1 maps\\T.png\nnewmtl y\n  map_kd T2.jpg\nmap_Ka amb.png\n";
    assert_eq!(side_names(mtl, Some("a.mtl")), ["maps\\T.png", "T2.jpg"]);
    let gltf = br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"x.bin","byteLength":4},{"uri":"data:application/octet-stream;base64,AAAA","byteLength":3}],"images":[{"uri":"my%20tex.png"},{"bufferView":0,"mimeType":"image/png"}]}"#;
    assert_eq!(side_names(gltf, Some("m.gltf")), ["x.bin", "my tex.png"]);
    let ply = b"ply\nformat ascii 1.0\ncomment TextureFile skin.jpg\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    assert_eq!(side_names(ply, Some("m.ply")), ["skin.jpg"]);
    assert!(side_names(b"solid x\nendsolid x\n", Some("m.stl")).is_empty());
}
