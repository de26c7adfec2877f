//! PlayCanvas's compressed PLY against splat-transform itself: the files
//! in tests/data were written by `splat-transform` 2.7.1 (npm
//! @playcanvas/splat-transform) from genmesh scenes (`genmesh.py gaussians
//! --splats 300 --sh 3 --seed 7`, `--splats 260 --sh 1 --seed 8`,
//! `--splats 200 --sh 0 --seed 9`) as `shN.compressed.ply`, and each read
//! back and written out uncompressed by the same tool as
//! `shN.decompressed.ply`. Our decoding must give its values bit for bit.

use std::path::PathBuf;

use meshlight_ply::{Column, PropertyData, ReadOptions};
use meshlight_splat::compressed::{decompress, is_compressed};
use meshlight_splat::{Gaussians, SplatError, is_splat_scene};

fn data(name: &str) -> Vec<u8> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn read(bytes: &[u8]) -> meshlight_ply::PlyData {
    meshlight_ply::read(bytes, &ReadOptions::default()).expect("a PLY")
}

#[test]
fn decoding_gives_splat_transforms_values_bit_for_bit() {
    for (degree, rest) in [(0, 0), (1, 9), (3, 45)] {
        let packed = read(&data(&format!("sh{degree}.compressed.ply")));
        assert!(is_compressed(&packed.header.elements));
        assert!(is_splat_scene(&packed.header.elements));
        let ours = decompress(packed).expect("decodes");
        let theirs = read(&data(&format!("sh{degree}.decompressed.ply")));
        let vertex = theirs.element("vertex").unwrap();
        assert_eq!(ours.count as u64, vertex.def.count);
        assert_eq!(ours.columns.len(), 14 + rest, "SH degree {degree}");
        let names: Vec<&str> = vertex
            .def
            .properties
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        let ours_names: Vec<&str> = ours.columns.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(ours_names, names, "the columns in splat-transform's order");
        for (name, values) in &ours.columns {
            let Some(PropertyData::Scalar(Column::F32(want))) = vertex.property(name) else {
                panic!("{name} is not a float column in the reference");
            };
            let diff = values
                .iter()
                .zip(want)
                .position(|(a, b)| a.to_bits() != b.to_bits());
            assert_eq!(
                diff,
                None,
                "SH {degree}, {name}: ours {:?}, splat-transform {:?}",
                diff.map(|i| values[i]),
                diff.map(|i| want[i])
            );
        }
    }
}

#[test]
fn a_compressed_scene_is_the_scene_of_its_decompressed_file() {
    for degree in [0, 1, 3] {
        let a = Gaussians::from_ply(read(&data(&format!("sh{degree}.compressed.ply")))).unwrap();
        let b = Gaussians::from_ply(read(&data(&format!("sh{degree}.decompressed.ply")))).unwrap();
        assert_eq!(a.sh_degree, degree);
        assert_eq!(a, b, "SH degree {degree}");
    }
}

/// A compressed file of one chunk, made here byte by byte.
fn one_chunk(ranges: &[f32], words: &[[u32; 4]], sh: Option<(usize, &[u8])>) -> Vec<u8> {
    let mut head = String::from("ply\nformat binary_little_endian 1.0\nelement chunk 1\n");
    let names = [
        "min_x",
        "min_y",
        "min_z",
        "max_x",
        "max_y",
        "max_z",
        "min_scale_x",
        "min_scale_y",
        "min_scale_z",
        "max_scale_x",
        "max_scale_y",
        "max_scale_z",
        "min_r",
        "min_g",
        "min_b",
        "max_r",
        "max_g",
        "max_b",
    ];
    for n in &names[..ranges.len()] {
        head += &format!("property float {n}\n");
    }
    head += &format!("element vertex {}\n", words.len());
    for n in [
        "packed_position",
        "packed_rotation",
        "packed_scale",
        "packed_color",
    ] {
        head += &format!("property uint {n}\n");
    }
    if let Some((k, _)) = sh {
        head += &format!("element sh {}\n", words.len());
        for j in 0..k {
            head += &format!("property uchar f_rest_{j}\n");
        }
    }
    head += "end_header\n";
    let mut out = head.into_bytes();
    for r in ranges {
        out.extend(r.to_le_bytes());
    }
    for w in words {
        for v in w {
            out.extend(v.to_le_bytes());
        }
    }
    if let Some((_, bytes)) = sh {
        out.extend(bytes);
    }
    out
}

#[test]
fn the_packed_words_decode_as_the_format_defines_them() {
    // Positions over [-1, 3] x [0, 2] x [10, 20], log scales over [-4, 0].
    let ranges = [
        -1.0, 0.0, 10.0, 3.0, 2.0, 20.0, -4.0, -4.0, -4.0, 0.0, 0.0, 0.0,
    ];
    // Splat 0: every field at its top; splat 1: every field at zero, the
    // rotation's largest component (w, index 0) 1 and the rest 0 (512 of
    // 1023 is 0.5 + 1/2046); colour bytes 0x80 and opacity 0xC0.
    let mid = 512u32;
    let words = [
        [u32::MAX, 3 << 30, u32::MAX, 0xFFFF_FFFE],
        [0, (mid << 20) | (mid << 10) | mid, 0, 0x8080_80C0],
    ];
    let g = decompress(read(&one_chunk(&ranges, &words, None))).unwrap();
    let col = |name: &str| &g.columns.iter().find(|(n, _)| n == name).unwrap().1;
    assert_eq!([col("x")[0], col("y")[0], col("z")[0]], [3.0, 2.0, 20.0]);
    assert_eq!([col("x")[1], col("y")[1], col("z")[1]], [-1.0, 0.0, 10.0]);
    assert_eq!(col("scale_0")[0], 0.0);
    assert_eq!(col("scale_2")[1], -4.0);
    // Colour 255/255 = 1 is f_dc (1 - 0.5) / C0; 128/255 is (128/255 - 0.5) / C0.
    let c0 = 0.282_094_791_773_878_14_f64;
    assert_eq!(col("f_dc_1")[0], (0.5 / c0) as f32);
    assert_eq!(col("f_dc_0")[1], ((128.0 / 255.0 - 0.5) / c0) as f32);
    // Opacity byte 254 is the logit of 254/255; 192 of 192/255.
    let logit = |p: f64| (p / (1.0 - p)).ln();
    assert!((f64::from(col("opacity")[0]) - logit(254.0 / 255.0)).abs() < 1e-5);
    assert!((f64::from(col("opacity")[1]) - logit(192.0 / 255.0)).abs() < 1e-5);
    // Rotation 0: index 3 (rot_3) is the largest, the others all
    // (0 - 0.5) * √2 = -1/√2, so the largest is sqrt(max(0, 1 - 3/2)) = 0.
    let s = -std::f64::consts::FRAC_1_SQRT_2 as f32;
    assert_eq!(
        [
            col("rot_0")[0],
            col("rot_1")[0],
            col("rot_2")[0],
            col("rot_3")[0]
        ],
        [s, s, s, 0.0]
    );
    // Rotation 1: rot_0 (w) is the largest, nearly 1; the rest are 1/1023.
    let small = ((512.0 / 1023.0 - 0.5) * std::f64::consts::SQRT_2) as f32;
    assert_eq!(col("rot_1")[1], small);
    assert!((col("rot_0")[1] - 1.0).abs() < 1e-5);
}

#[test]
fn chunk_colour_ranges_and_sh_bytes_decode() {
    let mut ranges = vec![0.0; 12];
    // Colours over [0.25, 0.75].
    ranges.extend([0.25, 0.25, 0.25, 0.75, 0.75, 0.75]);
    let words = [[0, 0, 0, 0xFF00_80FF]];
    let sh: Vec<u8> = (0..9).map(|j| [0, 255, 100][j % 3]).collect();
    let g = decompress(read(&one_chunk(&ranges, &words, Some((9, &sh))))).unwrap();
    let col = |name: &str| g.columns.iter().find(|(n, _)| n == name).unwrap().1[0];
    let c0 = 0.282_094_791_773_878_14_f64;
    let dc = |t: f64| ((0.25 * (1.0 - t) + 0.75 * t) - 0.5) / c0;
    assert!((f64::from(col("f_dc_0")) - dc(1.0)).abs() < 1e-6);
    assert!((f64::from(col("f_dc_1")) - dc(0.0)).abs() < 1e-6);
    assert!((f64::from(col("f_dc_2")) - dc(128.0 / 255.0)).abs() < 1e-6);
    // Byte 0 is -4, 255 is +4, and 100 the middle of its step: (100.5 / 256 - 0.5) * 8.
    assert_eq!([col("f_rest_0"), col("f_rest_1")], [-4.0, 4.0]);
    assert_eq!(col("f_rest_2"), ((100.5 / 256.0 - 0.5) * 8.0) as f32);
    let scene = Gaussians::from_ply(read(&one_chunk(&ranges, &words, Some((9, &sh))))).unwrap();
    assert_eq!(scene.sh_degree, 1);
}

#[test]
fn a_broken_layout_is_named() {
    let ranges = [0.0; 12];
    // Two chunks declared for one splat.
    let mut bytes = one_chunk(&ranges, &[[0; 4]], None);
    let text = String::from_utf8_lossy(&bytes).replacen("element chunk 1", "element chunk 2", 1);
    bytes = text.into_bytes();
    bytes.extend([0u8; 48]);
    let e = Gaussians::from_ply(read(&bytes)).unwrap_err();
    assert!(
        matches!(&e, SplatError::Compressed(m) if m.contains("2 rows") && m.contains("1 chunks")),
        "{e}"
    );
    // An sh element of 10 coefficients makes no degree.
    let e = Gaussians::from_ply(read(&one_chunk(&ranges, &[[0; 4]], Some((10, &[0; 10])))))
        .unwrap_err();
    assert_eq!(e, SplatError::RestCount(10));
    // A packed word that is not a uint.
    let bytes = one_chunk(&ranges, &[[0; 4]], None);
    let text = String::from_utf8_lossy(&bytes).replacen(
        "property uint packed_scale",
        "property int packed_scale",
        1,
    );
    let e = Gaussians::from_ply(read(text.as_bytes())).unwrap_err();
    assert!(
        matches!(&e, SplatError::Compressed(m) if m.contains("packed_scale") && m.contains("int")),
        "{e}"
    );
}

/// The decoded scene as a PLY of its own (what Python's `read` hands out)
/// writes and reads back as the same scene.
#[test]
fn the_decoded_ply_is_the_same_scene() {
    let packed = read(&data("sh1.compressed.ply"));
    let want = Gaussians::from_ply(packed.clone()).unwrap();
    let ply = decompress(packed).unwrap().into_ply(vec!["decoded".into()]);
    let mut bytes = Vec::new();
    meshlight_ply::write(&ply, meshlight_ply::Format::BinaryLittleEndian, &mut bytes).unwrap();
    let back = read(&bytes);
    assert_eq!(back.header.comments, ["decoded"]);
    assert!(!is_compressed(&back.header.elements));
    assert_eq!(Gaussians::from_ply(back).unwrap(), want);
}
