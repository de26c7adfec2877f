//! Test helpers: an independent PLY encoder and value generators.
//!
//! The encoder here is deliberately separate from the crate's writer, so the
//! reader is checked against bytes that the crate did not produce.

#![allow(dead_code)]

use meshlight_ply::{Column, ScalarType};

/// A property for the test encoder.
#[derive(Clone, Debug)]
pub enum Prop {
    Scalar(String, ScalarType, Vec<f64>),
    List(String, ScalarType, ScalarType, Vec<Vec<f64>>),
}

/// An element for the test encoder.
#[derive(Clone, Debug)]
pub struct Elem {
    pub name: String,
    pub count: usize,
    pub props: Vec<Prop>,
}

fn put(ty: ScalarType, v: f64, be: bool, out: &mut Vec<u8>) {
    macro_rules! b {
        ($x:expr) => {
            if be {
                out.extend_from_slice(&$x.to_be_bytes())
            } else {
                out.extend_from_slice(&$x.to_le_bytes())
            }
        };
    }
    match ty {
        ScalarType::I8 => b!(v as i8),
        ScalarType::U8 => b!(v as u8),
        ScalarType::I16 => b!(v as i16),
        ScalarType::U16 => b!(v as u16),
        ScalarType::I32 => b!(v as i32),
        ScalarType::U32 => b!(v as u32),
        ScalarType::F32 => b!(v as f32),
        ScalarType::F64 => b!(v),
    }
}

fn text(ty: ScalarType, v: f64, row: usize) -> String {
    match ty {
        ScalarType::F32 if row % 3 == 1 => format!("{:e}", v as f32),
        ScalarType::F32 => format!("{}", v as f32),
        ScalarType::F64 if row % 3 == 1 => format!("{v:e}"),
        ScalarType::F64 => format!("{v}"),
        _ => format!("{}", v as i64),
    }
}

/// Encodes elements as a PLY file. `format` is "ascii", "binary_little_endian" or "binary_big_endian".
pub fn encode(format: &str, elems: &[Elem]) -> Vec<u8> {
    let mut out =
        format!("ply\nformat {format} 1.0\ncomment made by the test encoder\n").into_bytes();
    for e in elems {
        out.extend_from_slice(format!("element {} {}\n", e.name, e.count).as_bytes());
        for p in &e.props {
            let line = match p {
                Prop::Scalar(n, t, _) => format!("property {} {n}\n", t.name()),
                Prop::List(n, c, i, _) => format!("property list {} {} {n}\n", c.name(), i.name()),
            };
            out.extend_from_slice(line.as_bytes());
        }
    }
    out.extend_from_slice(b"end_header\n");
    let be = format == "binary_big_endian";
    for e in elems {
        for row in 0..e.count {
            let mut tokens: Vec<String> = Vec::new();
            for p in &e.props {
                match p {
                    Prop::Scalar(_, t, v) => {
                        if format == "ascii" {
                            tokens.push(text(*t, v[row], row));
                        } else {
                            put(*t, v[row], be, &mut out);
                        }
                    }
                    Prop::List(_, c, i, v) => {
                        let items = &v[row];
                        if format == "ascii" {
                            tokens.push(items.len().to_string());
                            tokens.extend(items.iter().map(|&x| text(*i, x, row)));
                        } else {
                            put(*c, items.len() as f64, be, &mut out);
                            for &x in items {
                                put(*i, x, be, &mut out);
                            }
                        }
                    }
                }
            }
            if format == "ascii" {
                out.extend_from_slice(tokens.join(" ").as_bytes());
                out.push(b'\n');
            }
        }
    }
    out
}

/// A deterministic value of `ty` for row `i`, covering the type's extremes.
pub fn value(ty: ScalarType, i: usize) -> f64 {
    let h = (i as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .rotate_left(17);
    match ty.int_range() {
        Some((lo, hi)) => match i % 7 {
            0 => lo as f64,
            1 => hi as f64,
            2 => 0.0,
            _ => (lo as i128 + (h as i128).rem_euclid(hi as i128 - lo as i128 + 1)) as f64,
        },
        None => {
            let x =
                ((h >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((i % 11) as i32 - 5);
            if ty == ScalarType::F32 {
                f64::from(x as f32)
            } else {
                x
            }
        }
    }
}

/// The column a scalar property of `ty` should decode to.
pub fn column(ty: ScalarType, v: &[f64]) -> Column {
    match ty {
        ScalarType::I8 => Column::I8(v.iter().map(|&x| x as i8).collect()),
        ScalarType::U8 => Column::U8(v.iter().map(|&x| x as u8).collect()),
        ScalarType::I16 => Column::I16(v.iter().map(|&x| x as i16).collect()),
        ScalarType::U16 => Column::U16(v.iter().map(|&x| x as u16).collect()),
        ScalarType::I32 => Column::I32(v.iter().map(|&x| x as i32).collect()),
        ScalarType::U32 => Column::U32(v.iter().map(|&x| x as u32).collect()),
        ScalarType::F32 => Column::F32(v.iter().map(|&x| x as f32).collect()),
        ScalarType::F64 => Column::F64(v.to_vec()),
    }
}

pub const FORMATS: [&str; 3] = ["ascii", "binary_little_endian", "binary_big_endian"];
/// The six integer types.
pub const INT_TYPES: [ScalarType; 6] = {
    let a = ScalarType::ALL;
    [a[0], a[1], a[2], a[3], a[4], a[5]]
};

/// A torus-like grid mesh: `n*n` vertices; quads when `quads`, else two triangles per cell,
/// and when `mixed`, every seventh quad left whole among triangles.
pub fn grid(n: usize, quads: bool, mixed: bool) -> (Vec<[f32; 3]>, Vec<Vec<u32>>) {
    let mut pos = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (
                i as f32 / n as f32 * std::f32::consts::TAU,
                j as f32 / n as f32 * std::f32::consts::TAU,
            );
            pos.push([
                (1.0 + 0.3 * v.cos()) * u.cos(),
                (1.0 + 0.3 * v.cos()) * u.sin(),
                0.3 * v.sin(),
            ]);
        }
    }
    let mut faces = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let a = (i * n + j) as u32;
            let b = (((i + 1) % n) * n + j) as u32;
            let c = (((i + 1) % n) * n + (j + 1) % n) as u32;
            let d = (i * n + (j + 1) % n) as u32;
            if quads || (mixed && (i * n + j).is_multiple_of(7)) {
                faces.push(vec![a, b, c, d]);
            } else {
                faces.push(vec![a, b, c]);
                faces.push(vec![a, c, d]);
            }
        }
    }
    (pos, faces)
}

/// Vertex and face elements for a mesh, with the given list types.
pub fn mesh_elems(
    pos: &[[f32; 3]],
    faces: &[Vec<u32>],
    count: ScalarType,
    item: ScalarType,
) -> Vec<Elem> {
    let axis = |k: usize| pos.iter().map(|p| f64::from(p[k])).collect::<Vec<_>>();
    vec![
        Elem {
            name: "vertex".into(),
            count: pos.len(),
            props: vec![
                Prop::Scalar("x".into(), ScalarType::F32, axis(0)),
                Prop::Scalar("y".into(), ScalarType::F32, axis(1)),
                Prop::Scalar("z".into(), ScalarType::F32, axis(2)),
            ],
        },
        Elem {
            name: "face".into(),
            count: faces.len(),
            props: vec![Prop::List(
                "vertex_indices".into(),
                count,
                item,
                faces
                    .iter()
                    .map(|f| f.iter().map(|&x| f64::from(x)).collect())
                    .collect(),
            )],
        },
    ]
}

#[allow(unused_imports)] // not every test file reads the corpus
pub use meshlight_testkit::corpus_dir;
