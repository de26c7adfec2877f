//! Inputs that once broke the reader, found by the fuzzer (`fuzz/`), by
//! proptest or by the decode matrix. Each runs the fuzz target's checks:
//! no panic, sequential and parallel strategies agree (data, errors and
//! warnings), strict mode follows the warnings, and a binary rewrite reads back.

use meshlight_ply::{Format, Parallel, PlyData, ReadOptions, read, read_mesh, write};

fn same(a: &PlyData, b: &PlyData) -> bool {
    format!("{:?}", a.elements) == format!("{:?}", b.elements)
        && a.header.elements == b.header.elements
        && a.header.comments == b.header.comments
}

fn check(bytes: &[u8]) {
    let seq = read(bytes, &ReadOptions::new().with_parallel(Parallel::Never));
    let par = read(bytes, &ReadOptions::new().with_parallel(Parallel::Always));
    match (&seq, &par) {
        (Ok(a), Ok(b)) => {
            assert!(same(a, b), "strategies differ:\n{a:?}\n{b:?}");
            assert_eq!(a.warnings, b.warnings);
        }
        (Err(a), Err(b)) => assert_eq!(a, b),
        _ => panic!("sequential {seq:?} vs parallel {par:?}"),
    }
    let strict = read(bytes, &ReadOptions::new().with_strict(true));
    match &seq {
        Ok(data) => {
            assert_eq!(strict.is_ok(), data.warnings.is_empty());
            let mut out = Vec::new();
            write(data, Format::BinaryBigEndian, &mut out).expect("write");
            assert!(same(
                data,
                &read(&out, &ReadOptions::new()).expect("read back")
            ));
            let _ = read_mesh(bytes, &ReadOptions::new());
        }
        Err(_) => assert!(strict.is_err()),
    }
}

/// proptest: every row's list empty made the binary decoder call `chunks_exact(0)`.
#[test]
fn binary_lists_empty_in_every_row() {
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement f 3\nproperty list uchar int l\nproperty short s\nend_header\n".to_vec();
    for s in [1i16, 2, 3] {
        bytes.push(0);
        bytes.extend_from_slice(&s.to_le_bytes());
    }
    check(&bytes);
    let data = read(&bytes, &ReadOptions::new()).expect("read");
    assert_eq!(data.elements[0].def.count, 3);
}

/// fuzz crash-c0faf2df: a header with no elements and no final newline.
#[test]
fn header_only_without_newline() {
    check(b"ply\nformat ascii 1.0\nend_header");
}

/// fuzz crash-5a174dba: the parallel driver did not report a missing final newline.
#[test]
fn parallel_reports_missing_final_newline() {
    let bytes = b"ply\r\nformat ascii 1.0\r\nelement vertex 1\r\nproperty uint a\r\nend_header\r\n4294967295";
    check(bytes);
    let data = read(bytes, &ReadOptions::new().with_parallel(Parallel::Always)).expect("read");
    assert_eq!(data.warnings.len(), 1);
    assert_eq!(data.warnings[0].location.line, Some(6));
}

/// fuzz crash-354ed03e: empty list elements came out as `Fixed(1)` from the parallel driver.
#[test]
fn empty_list_element_layout() {
    check(b"ply\nformat ascii 1.0\ncomment VCGLIB generated\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n");
}

/// decode matrix: an element that no chunk overlaps made `then_some` compute `b - a` with `b < a`.
#[test]
fn element_outside_every_chunk() {
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement face 2\nproperty list uchar int vertex_indices\nelement empty 0\nproperty double w\nelement vertex 40\nproperty float x\nend_header\n3 0 1 2\n4 0 1 2 3\n",
    );
    for i in 0..40 {
        text.push_str(&format!("{i}\n"));
    }
    check(text.as_bytes());
}

/// fuzz crash-2cfd9008: body line ends that differ from the header's went unreported in parallel.
#[test]
fn body_line_ends_differ_from_the_header() {
    for bytes in [
        &b"ply\nformat ascii 1.0\nelement v 2\nproperty uchar a\nend_header\n1\r\n2\r\n"[..],
        b"ply\r\nformat ascii 1.0\r\nelement v 2\r\nproperty uchar a\r\nend_header\r\n1\n2\r\n",
        b"ply\rformat ascii 1.0\relement v 2\rproperty uchar a\rend_header\r1\n2\n",
    ] {
        check(bytes);
        let data = read(bytes, &ReadOptions::new().with_parallel(Parallel::Always)).expect("read");
        assert!(
            data.warnings
                .iter()
                .any(|w| w.kind == meshlight_ply::WarningKind::MixedLineEndings)
        );
    }
}

/// fuzz crash-5664908c: a vertex element with no properties (the property line
/// was garbled into an unknown keyword) and a count of 2^64 - 1: the mesh view
/// sized its zero positions by the header count.
#[test]
fn property_less_element_with_a_huge_count() {
    let bytes = b"ply\r\nformat ascii 1.0\r\nelement vertex 18446744073709551615\r\nproperWWW ty double l\r\n\
element face 18446744073709551615\r\nend_header\r\n";
    check(bytes);
    // Each row of an element without properties takes a line (issue 15):
    // the missing lines are the end of the file, found at once, with no
    // allocation by the count.
    let e = read_mesh(bytes, &ReadOptions::new()).expect_err("no rows");
    assert!(
        matches!(e.kind, meshlight_ply::ErrorKind::UnexpectedEof { .. }),
        "{e}"
    );
}
