//! Bad input: a typed error with its place in the file, never a panic.

use meshlight_ply::{ErrorKind, ReadOptions, read, read_mesh};

/// A check on an error's kind.
type Is = fn(&ErrorKind) -> bool;

fn err(bytes: &[u8]) -> meshlight_ply::Error {
    match read(bytes, &ReadOptions::new()) {
        Ok(d) => panic!("accepted: {d:?}"),
        Err(e) => e,
    }
}

const HEAD: &str =
    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar c\nend_header\n";

#[test]
fn not_a_ply_file() {
    for bytes in [
        &b""[..],
        b"PLY\n",
        b"hello world",
        b"\x89PNG\r\n",
        b" ply\nformat ascii 1.0\nend_header\n",
    ] {
        assert_eq!(err(bytes).kind, ErrorKind::NotPly, "{bytes:?}");
    }
}

#[test]
fn header_errors_name_the_line() {
    let cases: &[(&str, Is, u64)] = &[
        (
            "ply\nformat ascii 2.0\nend_header\n",
            |k| matches!(k, ErrorKind::UnsupportedVersion(_)),
            2,
        ),
        (
            "ply\nformat text 1.0\nend_header\n",
            |k| matches!(k, ErrorKind::UnknownFormat(_)),
            2,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 1\nproperty bool b\nend_header\n",
            |k| matches!(k, ErrorKind::UnknownType(t) if t == "bool"),
            4,
        ),
        (
            "ply\nformat ascii 1.0\nelement v -1\nend_header\n",
            |k| matches!(k, ErrorKind::BadCount(_)),
            3,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 99999999999999999999999\nend_header\n",
            |k| matches!(k, ErrorKind::BadCount(_)),
            3,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 1\nelement v 1\nend_header\n",
            |k| matches!(k, ErrorKind::DuplicateElement(_)),
            4,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 1\nproperty int a\nproperty float a\nend_header\n",
            |k| matches!(k, ErrorKind::DuplicateProperty(_)),
            5,
        ),
        (
            "ply\nformat ascii 1.0\nproperty int a\nend_header\n",
            |k| *k == ErrorKind::PropertyOutsideElement,
            3,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 1\n",
            |k| *k == ErrorKind::MissingEndHeader,
            4,
        ),
        (
            "ply\nelement v 1\nend_header\n",
            |k| matches!(k, ErrorKind::BadFormatLine(_)),
            2,
        ),
        (
            "ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n",
            |k| matches!(k, ErrorKind::BadFormatLine(_)),
            3,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 1 2\nend_header\n",
            |k| matches!(k, ErrorKind::HeaderSyntax { .. }),
            3,
        ),
        (
            "ply\nformat ascii 1.0\nelement v 1\nproperty list uchar\nend_header\n",
            |k| matches!(k, ErrorKind::HeaderSyntax { .. }),
            4,
        ),
        (
            "ply\nformat ascii 1.0\nend_header extra\n",
            |k| matches!(k, ErrorKind::HeaderSyntax { .. }),
            3,
        ),
    ];
    for (text, kind, line) in cases {
        let e = err(text.as_bytes());
        assert!(kind(&e.kind), "{text:?}: {e}");
        assert_eq!(e.location.line, Some(*line), "{text:?}: {e}");
    }
}

#[test]
fn ascii_body_errors_name_line_element_row_and_property() {
    let cases: &[(&str, Is, u64, &str)] = &[
        (
            "1.5 7\n2.5 x\n",
            |k| matches!(k, ErrorKind::BadNumber { found, .. } if found == "x"),
            1,
            "c",
        ),
        (
            "1.5 7\n2.5 256\n",
            |k| matches!(k, ErrorKind::OutOfRange { .. }),
            1,
            "c",
        ),
        (
            "1.5 7\n2.5 -1\n",
            |k| matches!(k, ErrorKind::OutOfRange { .. }),
            1,
            "c",
        ),
        (
            "1.5 7\n2.5 3.0\n",
            |k| matches!(k, ErrorKind::BadNumber { .. }),
            1,
            "c",
        ),
        (
            "1.5 7\nabc 3\n",
            |k| matches!(k, ErrorKind::BadNumber { .. }),
            1,
            "x",
        ),
        (
            "1.5 7\n2.5\n",
            |k| matches!(k, ErrorKind::UnexpectedEol { .. }),
            1,
            "c",
        ),
        (
            "1.5 7 9\n2.5 3\n",
            |k| matches!(k, ErrorKind::ExtraTokens { .. }),
            0,
            "c",
        ),
    ];
    for (body, kind, row, prop) in cases {
        let text = format!("{HEAD}{body}");
        let e = err(text.as_bytes());
        assert!(kind(&e.kind), "{body:?}: {e}");
        assert_eq!(e.location.element.as_deref(), Some("vertex"), "{e}");
        assert_eq!(e.location.row, Some(*row), "{e}");
        assert_eq!(e.location.property.as_deref(), Some(*prop), "{e}");
        assert_eq!(e.location.line, Some(7 + row), "{e}");
        let message = e.to_string();
        assert!(
            message.contains(&format!("line {}", 7 + row)) && message.contains("'vertex'"),
            "{message}"
        );
    }
    let e = err(format!("{HEAD}1.5 7\n").as_bytes());
    assert!(
        matches!(
            e.kind,
            ErrorKind::UnexpectedEof { .. } | ErrorKind::TooManyRows { .. }
        ),
        "{e}"
    );
}

#[test]
fn binary_body_errors_name_byte_row_and_property() {
    let head = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty short s\nend_header\n";
    let mut bytes = head.to_vec();
    bytes.extend_from_slice(&1.0f32.to_be_bytes());
    bytes.extend_from_slice(&7i16.to_be_bytes());
    bytes.extend_from_slice(&2.0f32.to_be_bytes());
    bytes.extend_from_slice(&8i16.to_be_bytes());
    bytes.extend_from_slice(&3.0f32.to_be_bytes());
    bytes.push(0);
    let e = err(&bytes);
    assert!(matches!(e.kind, ErrorKind::UnexpectedEof { .. }), "{e}");
    assert_eq!(e.location.row, Some(2));
    assert_eq!(e.location.property.as_deref(), Some("s"));
    assert_eq!(e.location.offset, bytes.len() as u64);

    let head = b"ply\nformat binary_little_endian 1.0\nelement face 2\nproperty list char int vertex_indices\nend_header\n";
    let mut bytes = head.to_vec();
    bytes.push(1);
    bytes.extend_from_slice(&5i32.to_le_bytes());
    bytes.push(0xFF); // -1 as a char count
    let e = err(&bytes);
    assert!(matches!(e.kind, ErrorKind::BadListCount(_)), "{e}");
    assert_eq!(e.location.row, Some(1));
    assert_eq!(e.location.offset, (head.len() + 5) as u64);
}

#[test]
fn face_index_out_of_range() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0\n1\n2\n3 0 1 2\n3 0 1 3\n";
    let e = read_mesh(text.as_bytes(), &ReadOptions::new()).expect_err("index 3 of 3");
    assert_eq!(
        e.kind,
        ErrorKind::IndexOutOfRange {
            index: 3,
            vertices: 3
        }
    );
    assert_eq!(e.location.element.as_deref(), Some("face"));
    assert_eq!(e.location.row, Some(1));
    let text = text.replace("3 0 1 3", "3 0 -1 2");
    let e = read_mesh(text.as_bytes(), &ReadOptions::new()).expect_err("negative index");
    assert_eq!(
        e.kind,
        ErrorKind::IndexOutOfRange {
            index: -1,
            vertices: 3
        }
    );
}

#[test]
fn errors_through_the_path_api_name_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("broken.ply");
    std::fs::write(&path, format!("{HEAD}1.5 x\n")).expect("write");
    let e = meshlight_ply::read_file(&path, &ReadOptions::new()).expect_err("broken");
    let message = e.to_string();
    assert!(
        message.starts_with(&path.display().to_string()),
        "{message}"
    );
    let missing = dir.path().join("missing.ply");
    let e = meshlight_ply::read_file(&missing, &ReadOptions::new()).expect_err("missing");
    assert!(matches!(e.kind, ErrorKind::Io(_)));
    assert!(e.to_string().contains("missing.ply"));
}

#[test]
fn a_face_index_out_of_range_names_its_line_row_and_byte() {
    // Ascii, with a blank line among the rows (skipped, as the reader does).
    let text = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n\n0 1 0\n3 0 1 2\n3 0 1 7\n";
    let e = read_mesh(text, &ReadOptions::new()).unwrap_err();
    assert!(
        matches!(e.kind, ErrorKind::IndexOutOfRange { index: 7, .. }),
        "{e}"
    );
    assert_eq!(e.location.line, Some(15), "{e}");
    assert_eq!(e.location.row, Some(1));
    assert_eq!(e.location.element.as_deref(), Some("face"));
    let at = text.iter().rposition(|&b| b == b'7').unwrap();
    assert_eq!(e.location.offset, at as u64, "{e}");
    // Binary, both byte orders, with a scalar before the list.
    for big in [false, true] {
        let fmt = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let mut b = format!(
            "ply\nformat {fmt} 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\nend_header\n"
        )
        .into_bytes();
        let head = b.len();
        let put = |b: &mut Vec<u8>, v: i32| {
            b.extend_from_slice(&if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            });
        };
        for _ in 0..9 {
            b.extend_from_slice(&[0, 0, 0, 0]);
        }
        for face in [[0, 1, 2], [0, 9, 2]] {
            b.extend_from_slice(&[1, 3]);
            for v in face {
                put(&mut b, v);
            }
        }
        let e = read_mesh(&b, &ReadOptions::new()).unwrap_err();
        assert!(
            matches!(e.kind, ErrorKind::IndexOutOfRange { index: 9, .. }),
            "{e}"
        );
        // The second face's second index: 36 bytes of vertices, one face
        // of 14 bytes, then flags, count and the first index.
        assert_eq!(e.location.offset, (head + 36 + 14 + 2 + 4) as u64, "{e}");
        assert_eq!(e.location.line, None);
    }
}
