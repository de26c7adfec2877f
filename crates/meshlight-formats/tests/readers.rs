//! The OBJ, STL and OFF readers on files written by hand here, with the
//! expected meshes worked out from the file text.

use meshlight_formats::{Error, Format, Loaded, Place, detect, no_side_files, read_mesh};
use meshlight_ply::{Faces, ReadOptions};

fn read(bytes: &[u8], name: &str) -> Result<Loaded, Error> {
    read_mesh(bytes, Some(name), &no_side_files, &ReadOptions::new())
}

fn foreign(e: Error) -> meshlight_formats::ForeignError {
    match e {
        Error::Foreign(f) => *f,
        Error::Ply(p) => panic!("a PLY error: {p}"),
    }
}

/// A binary STL of `facets` (three corners each) with `attrs` and an 80-byte
/// header starting with `head`.
fn binary_stl(head: &[u8], facets: &[[[f32; 3]; 3]], attrs: &[u16]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..head.len()].copy_from_slice(head);
    b.extend((facets.len() as u32).to_le_bytes());
    for (f, a) in facets.iter().zip(attrs) {
        b.extend([0u8; 12]);
        for c in f {
            for v in c {
                b.extend(v.to_le_bytes());
            }
        }
        b.extend(a.to_le_bytes());
    }
    b
}

const QUAD: [[[f32; 3]; 3]; 2] = [
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
    [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
];

#[test]
fn binary_stl_starting_with_solid_is_binary_and_welded() {
    // SolidWorks writes "solid" at the start of binary files: the size
    // (84 + 50 * 2) decides.
    let b = binary_stl(b"solid SolidWorks binary", &QUAD, &[0, 0]);
    assert_eq!(detect(&b, Some("part.stl")), Format::Stl);
    let l = read(&b, "part.stl").expect("binary");
    assert_eq!(l.format, Format::Stl);
    // 6 corners, 4 distinct positions, in the order first seen.
    assert_eq!(
        l.mesh.positions,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0]
        ]
    );
    assert_eq!(
        l.mesh.faces,
        Faces::Triangles {
            indices: vec![0, 1, 2, 0, 2, 3]
        }
    );
    assert!(l.mesh.face_colors.is_none(), "no attribute flag, no colour");
    assert!(l.details.iter().any(|(k, v)| k == "facets" && v == "2"));
}

#[test]
fn welding_is_bit_for_bit() {
    // -0.0 == 0.0 as numbers, yet they are different bits: two vertices.
    let f = [
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[-0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    ];
    let l = read(&binary_stl(b"", &f, &[0, 0]), "a.stl").expect("stl");
    assert_eq!(l.mesh.positions.len(), 4);
}

#[test]
fn viscam_and_magics_colours() {
    // VisCAM / SolidView: bit 15 set, red in 10-14, green 5-9, blue 0-4.
    let red = 0x8000 | (31 << 10);
    let blueish = 0x8000 | 16; // blue 16/31
    let l = read(&binary_stl(b"", &QUAD, &[red, blueish]), "c.stl").expect("stl");
    let c = l.mesh.face_colors.expect("colours");
    assert_eq!(c[0], [255, 0, 0, 255]);
    // 16 * 255 / 31 = 131.6, rounded: 132.
    assert_eq!(c[1], [0, 0, 132, 255]);

    // Magics: COLOR= in the header gives the object colour; bit 15 clear is
    // the facet's own colour with red in bits 0-4; set is the object's.
    let mut head = b"COLOR=".to_vec();
    head.extend([10, 20, 30, 255]);
    let own_red = 31u16;
    let l = read(&binary_stl(&head, &QUAD, &[own_red, 0x8000]), "m.stl").expect("stl");
    let c = l.mesh.face_colors.expect("colours");
    assert_eq!(c[0], [255, 0, 0, 255]);
    assert_eq!(c[1], [10, 20, 30, 255]);
}

#[test]
fn truncated_binary_stl_names_the_offset() {
    let mut b = binary_stl(b"", &QUAD, &[0, 0]);
    b.truncate(84 + 50 + 20);
    let e = foreign(read(&b, "cut.stl").expect_err("truncated"));
    assert_eq!(e.format, Format::Stl);
    assert_eq!(e.place, Place::Offset(134), "after the one whole facet");
    assert!(e.message.contains("declares 2 facets"), "{}", e.message);
    assert_eq!(e.path.as_deref(), Some("cut.stl"));
    // A lying count: a billion facets in a small file, refused before any
    // allocation for them.
    let mut b = binary_stl(b"", &QUAD, &[0, 0]);
    b[80..84].copy_from_slice(&1_000_000_000u32.to_le_bytes());
    let e = foreign(read(&b, "lie.stl").expect_err("lying count"));
    assert!(e.message.contains("truncated"), "{}", e.message);
    // A cut binary file whose header starts with "solid" is still binary.
    let mut b = binary_stl(b"solid by SolidWorks", &QUAD, &[0, 0]);
    b.truncate(120);
    let e = foreign(read(&b, "cut.stl").expect_err("truncated"));
    assert_eq!(e.place, Place::Offset(84), "{e}");
}

#[test]
fn ascii_stl_with_spaces_several_solids_and_an_empty_one() {
    let text = "  solid first\n   facet normal 0 0 1\n    outer loop\n     vertex 0 0 0\n     vertex 1 0 0\n     vertex 1 1 0\n    endloop\n   endfacet\n  endsolid first\nsolid empty\nendsolid empty\nsolid second\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid second\n";
    assert_eq!(detect(text.as_bytes(), None), Format::Stl);
    let l = read(text.as_bytes(), "s.stl").expect("ascii");
    assert_eq!(l.mesh.positions.len(), 4, "the shared corners welded");
    assert_eq!(l.mesh.faces.len(), 2);
    let solids = &l
        .details
        .iter()
        .find(|(k, _)| k == "solids")
        .expect("solids")
        .1;
    assert_eq!(solids, "first 1 facets, empty 0 facets, second 1 facets");
}

#[test]
fn ascii_stl_errors_name_the_line() {
    let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 zero 0\n";
    let e = foreign(read(text.as_bytes(), "bad.stl").expect_err("bad number"));
    assert_eq!(e.place, Place::Line(5));
    assert!(e.message.contains("`zero`"), "{}", e.message);
    let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n";
    let e = foreign(read(text.as_bytes(), "two.stl").expect_err("two corners"));
    assert_eq!(e.place, Place::Line(6));
    let e = foreign(read(b"solid x\n", "open.stl").expect_err("no endsolid"));
    assert!(e.message.contains("endsolid"), "{}", e.message);
}

#[test]
fn off_variants() {
    // Comments, blank lines, the counts on the keyword's line, a quad and
    // a triangle with a byte colour and a float colour.
    let text = "# a comment\n\nOFF 4 2 0\n0 0 0\n1 0 0 # trailing comment\n1 1 0\n\n0 1 0\n4 0 1 2 3 255 0 0\n3 0 2 3 0.0 0.5 1.0 1.0\n";
    assert_eq!(
        detect(text.as_bytes(), Some("x.ply")),
        Format::Off,
        "content over name"
    );
    let l = read(text.as_bytes(), "a.off").expect("off");
    assert_eq!(l.mesh.positions.len(), 4);
    assert_eq!(
        l.mesh.faces,
        Faces::Polygons {
            offsets: vec![0, 4, 7],
            indices: vec![0, 1, 2, 3, 0, 2, 3]
        }
    );
    let fc = l.mesh.face_colors.expect("face colours");
    assert_eq!(fc[0], [255, 0, 0, 255]);
    assert_eq!(fc[1], [0, 128, 255, 255]);

    // COFF: vertex colours; NOFF: normals; 4OFF: divided by w.
    let l = read(
        b"COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 128\n3 0 1 2\n",
        "c.off",
    )
    .expect("coff");
    assert_eq!(l.mesh.colors.expect("colours")[2], [0, 0, 255, 128]);
    assert!(l.mesh.face_colors.is_none());
    let l = read(
        b"NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 -1\n3 0 1 2\n",
        "n.off",
    )
    .expect("noff");
    assert_eq!(l.mesh.normals.expect("normals")[2], [0.0, 0.0, -1.0]);
    let l = read(
        b"4OFF\n3 1 0\n2 4 6 2\n1 0 0 1\n0 1 0 0.5\n3 0 1 2\n",
        "h.off",
    )
    .expect("4off");
    assert_eq!(l.mesh.positions[0], [1.0, 2.0, 3.0]);
    assert_eq!(l.mesh.positions[2], [0.0, 2.0, 0.0]);
}

#[test]
fn binary_off() {
    let mut b = b"OFF BINARY\n".to_vec();
    for v in [3i32, 1, 0] {
        b.extend(v.to_be_bytes());
    }
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        b.extend(v.to_be_bytes());
    }
    for v in [3i32, 0, 1, 2, 4] {
        b.extend(v.to_be_bytes());
    }
    for v in [1f32, 0., 0., 1.] {
        b.extend(v.to_be_bytes());
    }
    let l = read(&b, "b.off").expect("binary off");
    assert_eq!(l.mesh.positions[1], [1.0, 0.0, 0.0]);
    assert_eq!(
        l.mesh.faces,
        Faces::Triangles {
            indices: vec![0, 1, 2]
        }
    );
    assert_eq!(l.mesh.face_colors.expect("colour")[0], [255, 0, 0, 255]);
    // Cut inside the faces: an offset, no panic.
    let e = foreign(read(&b[..b.len() - 6], "b.off").expect_err("cut"));
    assert!(matches!(e.place, Place::Offset(_)), "{e}");
}

#[test]
fn off_errors() {
    let e =
        foreign(read(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "i.off").expect_err("index"));
    assert_eq!(e.place, Place::Line(6));
    assert!(e.message.contains("vertex 3"), "{}", e.message);
    // A header that lies about its counts is refused before allocating.
    let e = foreign(read(b"OFF\n353535235358 6 0\n0 0 0\n", "big.off").expect_err("lie"));
    assert!(e.message.contains("cannot fit"), "{}", e.message);
    let e = foreign(
        read(
            b"OFF\n3 1 0\n0 0 0\n1 0 0\n# a comment to pad the file out\n",
            "short.off",
        )
        .expect_err("short"),
    );
    assert!(e.message.contains("vertex 2 of 3"), "{}", e.message);
}

fn side(name: &str) -> std::io::Result<Vec<u8>> {
    match name {
        "m.mtl" => Ok(b"newmtl red\nKd 1 0 0\nnewmtl plain\nKs 1 1 1\n".to_vec()),
        _ => Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "not here",
        )),
    }
}

#[test]
fn obj_negative_indices_polygons_colours_and_materials() {
    let text = "# cube corner\nmtllib m.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\ng quad\nusemtl red\nf -4 -3 -2 -1\ng tri\nusemtl plain\nf 1 2 3\n";
    assert_eq!(detect(text.as_bytes(), None), Format::Obj);
    let l = read_mesh(text.as_bytes(), Some("a.obj"), &side, &ReadOptions::new()).expect("obj");
    assert_eq!(
        l.mesh.positions.len(),
        4,
        "the file's vertex list, shared by both groups"
    );
    match &l.mesh.faces {
        Faces::Polygons { offsets, indices } => {
            assert_eq!(offsets, &[0, 4, 7]);
            assert_eq!(
                indices,
                &[0, 1, 2, 3, 0, 1, 2],
                "-4..-1 are the four vertices"
            );
        }
        f => panic!("the quad stays a polygon: {f:?}"),
    }
    assert_eq!(
        l.mesh.colors.as_ref().expect("v r g b")[1],
        [0, 255, 0, 255]
    );
    // Kd red for the quad; the material without Kd keeps the default grey.
    let fc = l.mesh.face_colors.expect("Kd");
    assert_eq!(fc, vec![[255, 0, 0, 255], [204, 204, 204, 255]]);
    assert!(l.notes.is_empty());
    let materials = &l
        .details
        .iter()
        .find(|(k, _)| k == "materials")
        .expect("m")
        .1;
    assert_eq!(materials, "red, plain");
}

#[test]
fn obj_missing_mtl_is_a_note_and_strict_refuses() {
    let text = "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let l = read_mesh(text.as_bytes(), Some("a.obj"), &side, &ReadOptions::new()).expect("obj");
    assert_eq!(l.mesh.faces.len(), 1);
    assert!(l.notes[0].contains("gone.mtl"), "{:?}", l.notes);
    let e = read_mesh(
        text.as_bytes(),
        Some("a.obj"),
        &side,
        &ReadOptions::new().with_strict(true),
    );
    assert!(e.is_err());
}

#[test]
fn obj_errors_name_the_line() {
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n";
    let e = foreign(read(text.as_bytes(), "i.obj").expect_err("index"));
    assert_eq!(e.place, Place::Line(5));
    let text = "v 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n";
    let e = foreign(read(text.as_bytes(), "n.obj").expect_err("number"));
    assert_eq!(e.place, Place::Line(2));
}

#[test]
fn obj_without_faces_is_a_point_cloud() {
    let l = read(b"v 0 0 0\nv 1 2 3\n", "p.obj").expect("points");
    assert_eq!(l.mesh.positions, vec![[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]);
    assert!(l.mesh.faces.is_empty());
}

#[test]
fn the_made_header_describes_the_mesh_view() {
    let l = read(
        b"COFF\n3 1 0\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n",
        "c.off",
    )
    .expect("coff");
    let names: Vec<&str> = l.header.elements[0]
        .properties
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    assert_eq!(names, ["x", "y", "z", "red", "green", "blue", "alpha"]);
    assert_eq!(l.header.elements[0].count, 3);
    assert_eq!(l.header.elements[1].count, 1);
}

/// `weld` over several blocks (its merge path) against a plain numbering by
/// first appearance, on corners that repeat across block boundaries.
#[test]
fn weld_numbers_by_first_corner_across_blocks() {
    // 700,000 corners drawn from 50,000 positions in a scrambled order, so
    // most positions appear in several blocks of 2^18 corners; one -0.0.
    let pos = |k: u64| -> [f32; 3] {
        let v = (k * 7919) % 50_000;
        [
            (v % 100) as f32,
            (v / 100) as f32,
            if v == 3 { -0.0 } else { 0.0 },
        ]
    };
    let corners: Vec<[f32; 3]> = (0..700_000u64)
        .map(|k| pos(k * 104_729 % 700_001))
        .collect();
    let (positions, indices) = meshlight_formats::weld(&corners);
    let mut seen = std::collections::HashMap::new();
    let mut want_positions = Vec::new();
    let want: Vec<u32> = corners
        .iter()
        .map(|p| {
            let k = p.map(f32::to_bits);
            *seen.entry(k).or_insert_with(|| {
                want_positions.push(*p);
                want_positions.len() as u32 - 1
            })
        })
        .collect();
    assert_eq!(indices, want);
    assert_eq!(positions.len(), want_positions.len());
    assert!(
        positions
            .iter()
            .zip(&want_positions)
            .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits))
    );
}

#[test]
fn obj_corners_with_their_own_texture_coordinates_become_vertices() {
    // A quad whose corners 1 and 3 use two texture coordinates each (a
    // seam): the distinct (v, vt) pairs are the vertices, in first-use order.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\nf 1/1 2/2 3/3\nf 1/5 3/3 4/4\n";
    let l = read(text.as_bytes(), "seam.obj").expect("obj");
    assert_eq!(
        l.mesh.positions,
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0]
        ]
    );
    assert_eq!(
        l.mesh.faces,
        Faces::Triangles {
            indices: vec![0, 1, 2, 3, 2, 4]
        }
    );
    let uvs = l.mesh.uvs.expect("uvs");
    assert_eq!(uvs[3], [0.5, 0.5]);
    assert_eq!(uvs[4], [0.0, 1.0]);
    // Corners that name their position's own vt and vn keep the file's list.
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nvn 0 0 1\nvn 0 0 1\nvn 0 0 -1\nvn 1 0 0\nf 1//1 2//2 3//3\n";
    let l = read(text.as_bytes(), "same.obj").expect("obj");
    assert_eq!(l.mesh.positions.len(), 4, "the unused vertex stays");
    assert_eq!(l.mesh.normals.expect("normals")[2], [0.0, 0.0, -1.0]);
}

#[test]
fn obj_relative_indices_across_chunks() {
    // 200,000 triangles of fresh vertices, each face written with negative
    // indices, so the parallel chunks must know how many vertices come
    // before them; and one positive index that points forward.
    let mut text = String::from("f 1 2 600000\n");
    for k in 0..200_000 {
        text.push_str(&format!("v {k} 0 0\nv {k} 1 0\nv {k} 0 1\nf -3 -2 -1\n"));
    }
    let l = read(text.as_bytes(), "big.obj").expect("obj");
    let Faces::Triangles { indices } = &l.mesh.faces else {
        panic!("triangles")
    };
    assert_eq!(&indices[..3], &[0, 1, 599_999]);
    for k in 0..200_000u32 {
        assert_eq!(
            &indices[3 + 3 * k as usize..6 + 3 * k as usize],
            &[3 * k, 3 * k + 1, 3 * k + 2]
        );
    }
}
