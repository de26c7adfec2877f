//! One logical mesh through every decoding path: ascii, binary little- and
//! big-endian; every scalar type; every list count and item type; the
//! sequential and the parallel strategies; the triangle fast path and the
//! general polygon path. All must give identical data.

mod common;

use common::*;
use meshlight_ply::{
    Column, Faces, ListLengths, Parallel, PropertyData, ReadOptions, ScalarType, read, read_mesh,
};

const MODES: [Parallel; 3] = [Parallel::Never, Parallel::Always, Parallel::Auto];

fn opts(p: Parallel) -> ReadOptions<'static> {
    ReadOptions::new().with_parallel(p).with_strict(true)
}

#[test]
fn every_scalar_type_in_every_format() {
    let rows = 300;
    let props: Vec<Prop> = ScalarType::ALL
        .iter()
        .map(|&t| {
            Prop::Scalar(
                format!("p_{}", t.name()),
                t,
                (0..rows).map(|i| value(t, i)).collect(),
            )
        })
        .collect();
    let elems = vec![Elem {
        name: "sample".into(),
        count: rows,
        props: props.clone(),
    }];
    for format in FORMATS {
        let bytes = encode(format, &elems);
        for mode in MODES {
            let data =
                read(&bytes, &opts(mode)).unwrap_or_else(|e| panic!("{format} {mode:?}: {e}"));
            let e = &data.elements[0];
            assert_eq!(e.def.count, rows as u64);
            for (p, prop) in props.iter().enumerate() {
                let Prop::Scalar(name, t, v) = prop else {
                    unreachable!()
                };
                assert_eq!(
                    e.properties[p],
                    PropertyData::Scalar(column(*t, v)),
                    "{format} {mode:?} property {name}"
                );
            }
        }
    }
}

#[test]
fn type_aliases_decode_like_classic_names() {
    let classic = b"ply\nformat ascii 1.0\nelement v 1\nproperty char a\nproperty uchar b\nproperty short c\nproperty ushort d\nproperty int e\nproperty uint f\nproperty float g\nproperty double h\nend_header\n-1 2 -3 4 -5 6 7.5 8.25\n";
    let sized = b"ply\nformat ascii 1.0\nelement v 1\nproperty int8 a\nproperty uint8 b\nproperty int16 c\nproperty uint16 d\nproperty int32 e\nproperty uint32 f\nproperty float32 g\nproperty float64 h\nend_header\n-1 2 -3 4 -5 6 7.5 8.25\n";
    let a = read(classic, &ReadOptions::new()).expect("classic");
    let b = read(sized, &ReadOptions::new()).expect("sized");
    assert_eq!(a.elements, b.elements);
    assert_eq!(
        a.elements[0].properties[6],
        PropertyData::Scalar(Column::F32(vec![7.5]))
    );
}

#[test]
fn every_list_count_and_item_type_in_every_format() {
    let (pos, faces) = grid(11, false, true); // 121 vertices: indices fit in a char
    for count in INT_TYPES {
        for item in INT_TYPES {
            let elems = mesh_elems(&pos, &faces, count, item);
            let mut reference: Option<meshlight_ply::PlyMesh> = None;
            for format in FORMATS {
                let bytes = encode(format, &elems);
                for mode in MODES {
                    let what = format!("{format} count {count} item {item} {mode:?}");
                    let data = read(&bytes, &opts(mode)).unwrap_or_else(|e| panic!("{what}: {e}"));
                    let PropertyData::List(l) = &data.elements[1].properties[0] else {
                        panic!("{what}")
                    };
                    assert_eq!(l.values.scalar_type(), item, "{what}");
                    assert_eq!(l.rows, faces.len(), "{what}");
                    for (r, f) in faces.iter().enumerate() {
                        let got: Vec<u32> =
                            l.row_range(r).map(|k| l.values.get_f64(k) as u32).collect();
                        assert_eq!(&got, f, "{what} row {r}");
                    }
                    let (_, mesh, _) = read_mesh(&bytes, &opts(mode)).expect("mesh");
                    match &reference {
                        None => reference = Some(mesh),
                        Some(r) => assert_eq!(&mesh, r, "{what}"),
                    }
                }
            }
        }
    }
}

/// Big enough to split over threads, in all formats: the triangle fast path
/// (every face a triangle) and the general path (mixed quads and triangles).
#[test]
fn big_mesh_all_paths_agree() {
    for (mixed, quads) in [(false, false), (true, false), (false, true)] {
        let (pos, faces) = grid(300, quads, mixed);
        let elems = mesh_elems(&pos, &faces, ScalarType::U8, ScalarType::I32);
        let mut reference = None;
        for format in FORMATS {
            let bytes = encode(format, &elems);
            for mode in MODES {
                let what = format!("{format} mixed={mixed} quads={quads} {mode:?}");
                let (_, mesh, warnings) =
                    read_mesh(&bytes, &opts(mode)).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert!(warnings.is_empty(), "{what}");
                assert_eq!(mesh.positions, pos, "{what}");
                match (&mesh.faces, mixed || quads) {
                    (Faces::Triangles { .. }, false) => {
                        let t = mesh.faces.triangles().expect("triangles");
                        assert_eq!(t.len(), faces.len(), "{what}");
                        assert!(t.iter().zip(&faces).all(|(a, b)| a[..] == b[..]), "{what}");
                    }
                    (Faces::Polygons { offsets, indices }, true) => {
                        assert_eq!(offsets.len(), faces.len() + 1, "{what}");
                        assert_eq!(
                            indices.len(),
                            faces.iter().map(Vec::len).sum::<usize>(),
                            "{what}"
                        );
                        for (i, f) in faces.iter().enumerate() {
                            assert_eq!(mesh.faces.face(i), &f[..], "{what} face {i}");
                        }
                    }
                    (other, _) => panic!(
                        "{what}: wrong face layout {:?}",
                        std::mem::discriminant(other)
                    ),
                }
                match &reference {
                    None => reference = Some(mesh),
                    Some(r) => assert_eq!(&mesh, r, "{what}"),
                }
            }
        }
        let data = read(
            &encode("binary_big_endian", &elems),
            &opts(Parallel::Always),
        )
        .expect("read");
        let PropertyData::List(l) = &data.elements[1].properties[0] else {
            panic!()
        };
        let uniform = matches!(l.lengths, ListLengths::Fixed(_));
        assert_eq!(uniform, !mixed, "uniform lists are stored without offsets");
    }
}

#[test]
fn elements_in_any_order_with_zero_counts_and_extra_elements() {
    let (pos, faces) = grid(5, true, false);
    let mut elems = mesh_elems(&pos, &faces, ScalarType::U8, ScalarType::U32);
    elems.reverse();
    elems.push(Elem {
        name: "empty".into(),
        count: 0,
        props: vec![Prop::Scalar("w".into(), ScalarType::F64, vec![])],
    });
    elems.insert(
        1,
        Elem {
            name: "material".into(),
            count: 2,
            props: vec![
                Prop::Scalar("shininess".into(), ScalarType::F32, vec![0.5, 32.0]),
                Prop::List(
                    "name".into(),
                    ScalarType::U16,
                    ScalarType::U8,
                    vec![vec![65.0, 66.0], vec![]],
                ),
            ],
        },
    );
    for format in FORMATS {
        let bytes = encode(format, &elems);
        for mode in MODES {
            let data =
                read(&bytes, &opts(mode)).unwrap_or_else(|e| panic!("{format} {mode:?}: {e}"));
            let names: Vec<&str> = data.elements.iter().map(|e| e.def.name.as_str()).collect();
            assert_eq!(names, ["face", "material", "vertex", "empty"]);
            let (_, mesh, _) = read_mesh(&bytes, &opts(mode)).expect("mesh");
            assert_eq!(mesh.positions, pos);
            assert_eq!(mesh.faces.len(), faces.len());
            assert_eq!(data.elements[3].def.count, 0);
            let PropertyData::List(l) = &data.elements[1].properties[1] else {
                panic!()
            };
            assert_eq!(l.row_len(0), 2);
            assert_eq!(l.row_len(1), 0);
        }
    }
}

/// Vertices with normals, colours and texture coordinates beside x, y, z: the
/// binary path that decodes positions straight into triples must agree with
/// the column path (ascii) on every attribute.
#[test]
fn vertex_attributes_agree_across_formats() {
    let n = 5000;
    let f = |k: usize| {
        (0..n)
            .map(|i| value(ScalarType::F32, i * 7 + k))
            .collect::<Vec<f64>>()
    };
    let c = |k: usize| {
        (0..n)
            .map(|i| ((i * 31 + k * 7) % 256) as f64)
            .collect::<Vec<f64>>()
    };
    let mut props = vec![Prop::Scalar("nx".into(), ScalarType::F32, f(0))];
    for (k, name) in ["x", "ny", "y", "nz", "z", "u", "v"].iter().enumerate() {
        props.push(Prop::Scalar((*name).into(), ScalarType::F32, f(k + 1)));
    }
    for (k, name) in ["red", "green", "blue", "alpha"].iter().enumerate() {
        props.push(Prop::Scalar((*name).into(), ScalarType::U8, c(k)));
    }
    let elems = vec![Elem {
        name: "vertex".into(),
        count: n,
        props,
    }];
    let mut reference = None;
    for format in FORMATS {
        for mode in MODES {
            let (_, mesh, _) = read_mesh(&encode(format, &elems), &opts(mode)).expect("mesh");
            assert_eq!(
                mesh.positions[3],
                [f(1)[3] as f32, f(3)[3] as f32, f(5)[3] as f32]
            );
            assert_eq!(
                mesh.normals.as_ref().expect("normals")[3][0],
                f(0)[3] as f32
            );
            assert_eq!(
                mesh.colors.as_ref().expect("colors")[3],
                [c(0)[3] as u8, c(1)[3] as u8, c(2)[3] as u8, c(3)[3] as u8]
            );
            assert_eq!(mesh.uvs.as_ref().expect("uvs").len(), n);
            match &reference {
                None => reference = Some(mesh),
                Some(r) => assert_eq!(&mesh, r, "{format} {mode:?}"),
            }
        }
    }
}
