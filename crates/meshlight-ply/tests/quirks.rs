//! Cosmetic deviations: accepted with a warning that names the line, and
//! rejected in strict mode. Real deviations: errors with their location.

mod common;

use meshlight_ply::{ErrorKind, Parallel, PropertyData, ReadOptions, WarningKind, read, read_mesh};

fn lenient() -> ReadOptions<'static> {
    ReadOptions::new()
}

fn strict() -> ReadOptions<'static> {
    ReadOptions::new().with_strict(true)
}

const CLEAN: &str = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nend_header\n1 2\n3 4\n";

/// Reads `text` leniently (expecting `warning` on `line`) and strictly (expecting an error).
fn cosmetic(
    text: &[u8],
    warning: fn(&WarningKind) -> bool,
    line: Option<u64>,
) -> meshlight_ply::PlyData {
    let data = read(text, &lenient()).unwrap_or_else(|e| panic!("lenient read failed: {e}"));
    let w = data
        .warnings
        .iter()
        .find(|w| warning(&w.kind))
        .unwrap_or_else(|| panic!("expected warning missing: {:?}", data.warnings));
    if line.is_some() {
        assert_eq!(w.location.line, line, "{w}");
    }
    let err = read(text, &strict()).expect_err("strict mode must reject");
    assert!(
        matches!(&err.kind, ErrorKind::Strict(k) if warning(k)),
        "{err}"
    );
    data
}

fn xs(data: &meshlight_ply::PlyData) -> Vec<f64> {
    let PropertyData::Scalar(c) = &data.elements[0].properties[0] else {
        panic!()
    };
    (0..c.len()).map(|i| c.get_f64(i)).collect()
}

#[test]
fn clean_file_has_no_warnings() {
    let data = read(CLEAN.as_bytes(), &strict()).expect("clean");
    assert!(data.warnings.is_empty());
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn trailing_whitespace_in_header() {
    let text = CLEAN
        .replace("ply\n", "ply \n")
        .replace("end_header\n", "end_header\t\n");
    let data = cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::HeaderWhitespace,
        Some(1),
    );
    assert_eq!(data.warnings[0].occurrences, 2);
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn blank_lines() {
    let text = CLEAN.replace("element vertex 2\n", "element vertex 2\n\n");
    cosmetic(text.as_bytes(), |k| *k == WarningKind::BlankLine, Some(4));
    let text = CLEAN.replace("1 2\n", "1 2\n   \n");
    let data = cosmetic(text.as_bytes(), |k| *k == WarningKind::BlankLine, Some(8));
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn cr_only_line_endings() {
    let text = CLEAN.replace('\n', "\r");
    let data = cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::CrLineEndings,
        Some(1),
    );
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn crlf_is_not_a_deviation() {
    let text = CLEAN.replace('\n', "\r\n");
    let data = read(text.as_bytes(), &strict()).expect("crlf");
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn mixed_line_endings() {
    let text = CLEAN.replace("property float y\n", "property float y\r\n");
    cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::MixedLineEndings,
        Some(5),
    );
    let text = CLEAN.replace("1 2\n", "1 2\r");
    let data = cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::MixedLineEndings,
        Some(7),
    );
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn comment_before_format_and_obj_info_anywhere() {
    let text = CLEAN.replace("ply\n", "ply\ncomment early\n");
    let data = cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::CommentBeforeFormat,
        Some(2),
    );
    assert_eq!(data.header.comments, ["early"]);
    let text = CLEAN.replace("end_header", "obj_info late one\nend_header");
    let data = cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::ObjInfoAfterElement,
        Some(6),
    );
    assert_eq!(data.header.obj_info, ["late one"]);
}

#[test]
fn unknown_keyword_is_read_as_a_comment() {
    let text = CLEAN.replace(
        "format ascii 1.0\n",
        "format ascii 1.0\nCreated by Blender 2.49\n",
    );
    let data = cosmetic(
        text.as_bytes(),
        |k| matches!(k, WarningKind::UnknownKeyword(w) if w == "Created"),
        Some(3),
    );
    assert_eq!(data.header.comments, ["Created by Blender 2.49"]);
}

#[test]
fn no_final_newline() {
    let text = CLEAN.trim_end();
    let data = cosmetic(text.as_bytes(), |k| *k == WarningKind::NoFinalNewline, None);
    assert_eq!(xs(&data), [1.0, 3.0]);
}

#[test]
fn bytes_after_the_last_element() {
    let text = format!("{CLEAN}5 6\n");
    cosmetic(
        text.as_bytes(),
        |k| matches!(k, WarningKind::TrailingData { bytes: 4 }),
        Some(9),
    );
    let mut bin =
        b"ply\nformat binary_little_endian 1.0\nelement v 1\nproperty uchar a\nend_header\n"
            .to_vec();
    bin.extend_from_slice(&[7, 0, 0]);
    let data = cosmetic(
        &bin,
        |k| matches!(k, WarningKind::TrailingData { bytes: 2 }),
        None,
    );
    assert_eq!(
        data.elements[0].properties[0],
        PropertyData::Scalar(meshlight_ply::Column::U8(vec![7]))
    );
}

#[test]
fn float_list_count_with_whole_values() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nelement face 1\nproperty list float int vertex_indices\nend_header\n0\n1\n2\n3.0 0 1 2\n";
    cosmetic(
        text.as_bytes(),
        |k| *k == WarningKind::FloatListCount,
        Some(6),
    );
    let (_, mesh, _) = read_mesh(text.as_bytes(), &lenient()).expect("mesh");
    assert_eq!(mesh.faces.face(0), [0, 1, 2]);
    let bad = text.replace("3.0 0 1 2", "2.5 0 1 2");
    let err = read(bad.as_bytes(), &lenient()).expect_err("non-whole count");
    assert!(matches!(err.kind, ErrorKind::BadListCount(_)), "{err}");
    assert_eq!(err.location.line, Some(11));
}

#[test]
fn float_literals_beyond_range_read_as_infinity() {
    let text = CLEAN.replace("1 2\n", "1e39 2\n");
    let data = cosmetic(
        text.as_bytes(),
        |k| matches!(k, WarningKind::FloatOverflow(_)),
        Some(7),
    );
    assert_eq!(xs(&data)[0], f64::INFINITY);
    let text = CLEAN
        .replace("float x", "double x")
        .replace("1 2\n", "-1e400 2\n");
    let data = cosmetic(
        text.as_bytes(),
        |k| matches!(k, WarningKind::FloatOverflow(_)),
        Some(7),
    );
    assert_eq!(xs(&data)[0], f64::NEG_INFINITY);
    // The warning names the token that overflowed, not an earlier one that fits its type.
    let text = CLEAN
        .replace("float x", "double x")
        .replace("1 2\n", "1e39 1e40\n");
    let data = read(text.as_bytes(), &lenient()).expect("overflow");
    let w = data
        .warnings
        .iter()
        .find(|w| matches!(w.kind, WarningKind::FloatOverflow(_)))
        .expect("warning");
    assert_eq!(w.kind, WarningKind::FloatOverflow("1e40".into()));
    assert_eq!(w.location.property.as_deref(), Some("y"));
    assert_eq!(xs(&data)[0], 1e39);
    // An explicit infinity is not an overflow.
    let text = CLEAN.replace("1 2\n", "inf 2\n");
    assert!(read(text.as_bytes(), &strict()).is_ok());
}

/// Big bodies with quirks take the sequential driver and give the same data and warnings.
#[test]
fn big_quirky_bodies_match_the_clean_parse() {
    let mut body = String::new();
    for i in 0..400_000 {
        body.push_str(&format!("{} {}.5 \n", i, i % 977));
    }
    let header = "ply\nformat ascii 1.0\nelement vertex 400000\nproperty float x\nproperty float y\nend_header\n";
    let clean = format!("{header}{body}");
    assert!(clean.len() > 4 << 20, "big enough to go parallel");
    let reference = read(clean.as_bytes(), &strict()).expect("clean");
    let variants = [
        (clean.replace('\n', "\r"), WarningKind::CrLineEndings),
        (
            clean.replacen("7 7.5 \n", "7 7.5 \n\n", 1),
            WarningKind::BlankLine,
        ),
        (
            clean.replacen("9 9.5 \n", "9 9.5 \r", 1),
            WarningKind::MixedLineEndings,
        ),
    ];
    for (text, kind) in variants {
        for mode in [Parallel::Auto, Parallel::Always] {
            let data = read(text.as_bytes(), &lenient().with_parallel(mode)).expect("quirky");
            assert_eq!(data.elements, reference.elements, "{kind:?} {mode:?}");
            assert!(
                data.warnings.iter().any(|w| w.kind == kind),
                "{kind:?}: {:?}",
                data.warnings
            );
        }
    }
}

#[test]
fn every_row_of_an_element_without_properties_takes_a_line() {
    // Three empty rows, then the next element's row.
    let ok = b"ply\nformat ascii 1.0\nelement marker 3\nelement vertex 1\nproperty float x\nend_header\n\n\n\n7\n";
    for parallel in [Parallel::Never, Parallel::Always] {
        let data = read(ok, &lenient().with_parallel(parallel)).unwrap();
        assert!(data.warnings.is_empty(), "{:?}", data.warnings);
        assert!(data.elements[0].properties.is_empty());
        let PropertyData::Scalar(c) = &data.elements[1].properties[0] else {
            panic!("x is a scalar")
        };
        assert_eq!(c.get_f64(0), 7.0);
    }
    // A value on such a row is extra: the first row's, with its line.
    let bad = b"ply\nformat ascii 1.0\nelement vertex 3\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n1 2\n\n\n";
    let e = read(bad, &lenient()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::ExtraTokens { .. }), "{e}");
    assert_eq!(e.location.line, Some(7));
    assert_eq!(e.location.row, Some(0));
    assert_eq!(e.location.element.as_deref(), Some("vertex"));
    // Too few lines for the rows is the end of the file, not a silent pass.
    let short = b"ply\nformat ascii 1.0\nelement marker 3\nend_header\n\n";
    let e = read(short, &lenient()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::UnexpectedEof { .. }), "{e}");
}
