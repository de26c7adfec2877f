//! Writer -> reader round trips: binary is bit-exact, ascii is value-exact.

mod common;

use meshlight_ply::{
    Column, ElementData, ElementDef, Format, Header, ListColumn, PlyData, PropertyData,
    PropertyDef, ReadOptions, ScalarType, read, write, write_file,
};
use proptest::prelude::*;

const FORMATS: [Format; 3] = [
    Format::Ascii,
    Format::BinaryLittleEndian,
    Format::BinaryBigEndian,
];

/// Same data, with floats compared bit for bit (NaN equals NaN of any payload in ascii).
fn same_columns(a: &Column, b: &Column, ascii: bool) -> bool {
    match (a, b) {
        (Column::F32(x), Column::F32(y)) => {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|(p, q)| p.to_bits() == q.to_bits() || (ascii && p.is_nan() && q.is_nan()))
        }
        (Column::F64(x), Column::F64(y)) => {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|(p, q)| p.to_bits() == q.to_bits() || (ascii && p.is_nan() && q.is_nan()))
        }
        _ => a == b,
    }
}

fn same(a: &PlyData, b: &PlyData, ascii: bool) -> bool {
    a.elements.len() == b.elements.len()
        && a.header.comments == b.header.comments
        && a.header.obj_info == b.header.obj_info
        && a.elements.iter().zip(&b.elements).all(|(x, y)| {
            x.def == y.def
                && x.properties
                    .iter()
                    .zip(&y.properties)
                    .all(|(p, q)| match (p, q) {
                        (PropertyData::Scalar(c), PropertyData::Scalar(d)) => {
                            same_columns(c, d, ascii)
                        }
                        (PropertyData::List(l), PropertyData::List(m)) => {
                            l.offsets() == m.offsets() && same_columns(&l.values, &m.values, ascii)
                        }
                        _ => false,
                    })
        })
}

fn write_bytes(data: &PlyData, format: Format) -> Vec<u8> {
    let mut out = Vec::new();
    write(data, format, &mut out).expect("write");
    out
}

#[test]
fn corpus_files_round_trip_in_every_format() {
    let dir = common::corpus_dir();
    let manifest =
        std::fs::read_to_string(dir.join("MANIFEST.tsv")).expect("corpus manifest (see .ci/run)");
    let mut n = 0;
    for line in manifest.lines().skip(1) {
        let file = line.split('\t').next().expect("file column");
        let Ok(original) = read(
            &std::fs::read(dir.join(file)).expect("file"),
            &ReadOptions::new(),
        ) else {
            continue;
        };
        for format in FORMATS {
            let bytes = write_bytes(&original, format);
            let back = read(&bytes, &ReadOptions::new())
                .unwrap_or_else(|e| panic!("{file} as {format}: {e}"));
            // What the writer writes is clean, except a float list count type kept from the input.
            assert!(
                back.warnings
                    .iter()
                    .all(|w| w.kind == meshlight_ply::WarningKind::FloatListCount),
                "{file} as {format}: {:?}",
                back.warnings
            );
            assert!(
                same(&original, &back, format == Format::Ascii),
                "{file} as {format}"
            );
            assert_eq!(back.header.format, format);
            if format != Format::Ascii {
                assert_eq!(
                    write_bytes(&back, format),
                    bytes,
                    "{file}: binary rewrite is bit-exact"
                );
            }
        }
        n += 1;
    }
    assert!(n > 150, "only {n} corpus files round-tripped");
}

#[test]
fn a_clean_binary_file_written_in_its_own_format_comes_back_byte_identical() {
    // Every corpus file read without a warning: the header keeps its own
    // comment places, type spellings and line ends (issue 18).
    let dir = common::corpus_dir();
    let manifest = std::fs::read_to_string(dir.join("MANIFEST.tsv")).expect("manifest");
    let mut n = 0;
    for line in manifest.lines().skip(1) {
        let file = line.split('\t').next().expect("file column");
        let bytes = std::fs::read(dir.join(file)).expect("file");
        let Ok(data) = read(&bytes, &ReadOptions::new().with_strict(true)) else {
            continue;
        };
        if data.header.format == Format::Ascii {
            // Ascii: the header comes back line for line (the values are
            // checked above).
            let out = write_bytes(&data, Format::Ascii);
            let head = |b: &[u8]| {
                let end = b.windows(10).position(|w| w == b"end_header").expect("end");
                b[..end].to_vec()
            };
            assert_eq!(
                String::from_utf8_lossy(&head(&out)),
                String::from_utf8_lossy(&head(&bytes)),
                "{file}"
            );
            continue;
        }
        assert!(write_bytes(&data, data.header.format) == bytes, "{file}");
        n += 1;
    }
    assert!(n >= 40, "only {n} binary files");
}

#[test]
fn comments_spellings_and_line_ends_stay_where_the_file_had_them() {
    let text = b"ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info scanner 7\r\nelement vertex 1\r\ncomment inside vertex\r\nproperty float32 x\r\nproperty uint8 c\r\ncomment after c\r\nelement face 1\r\nproperty list uint8 int32 vertex_indices\r\nend_header\r\n1.5 7\r\n3 0 0 0\r\n";
    let data = read(text, &ReadOptions::new()).expect("read");
    assert!(data.warnings.is_empty(), "{:?}", data.warnings);
    assert_eq!(write_bytes(&data, Format::Ascii), text.to_vec());
    // As binary, the same header lines with the new format line.
    let bin = write_bytes(&data, Format::BinaryLittleEndian);
    let want = String::from_utf8_lossy(text)
        .split("end_header")
        .next()
        .unwrap()
        .replace("format ascii", "format binary_little_endian");
    assert!(String::from_utf8_lossy(&bin).starts_with(&want));
    // A header made in memory keeps the classic layout: notes first.
    let mut h = data.header.clone();
    h.note_places.clear();
    let moved = PlyData {
        header: h,
        ..data.clone()
    };
    let out = String::from_utf8_lossy(&write_bytes(&moved, Format::Ascii)).into_owned();
    assert!(
        out.starts_with(
            "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\ncomment inside vertex\r\n"
        ),
        "{out}"
    );
}

#[test]
fn write_file_replaces_atomically_and_cleans_up_on_failure() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("out.ply");
    let data = read(
        b"ply\nformat ascii 1.0\nelement v 2\nproperty uchar a\nend_header\n1\n2\n",
        &ReadOptions::new(),
    )
    .expect("read");
    write_file(&data, Format::BinaryLittleEndian, &path).expect("write");
    let back = read(
        &std::fs::read(&path).expect("read back"),
        &ReadOptions::new(),
    )
    .expect("parse");
    assert!(same(&data, &back, false));
    // A list longer than its count type allows fails, and leaves the old file and no temp file.
    let mut bad = data.clone();
    bad.elements[0].def.properties[0] = PropertyDef::list("a", ScalarType::U8, ScalarType::U8);
    bad.elements[0].properties[0] = PropertyData::List(ListColumn::from_offsets(
        vec![0, 300, 300],
        Column::U8(vec![1; 300]),
    ));
    let err = write_file(&bad, Format::Ascii, &path).expect_err("300 items in a uchar count");
    assert!(err.to_string().contains("out.ply"), "{err}");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(names, ["out.ply"], "no temporary file is left behind");
    assert!(same(
        &read(&std::fs::read(&path).expect("old"), &ReadOptions::new()).expect("old"),
        &data,
        false
    ));
}

fn scalar_type() -> impl Strategy<Value = ScalarType> {
    prop::sample::select(ScalarType::ALL.to_vec())
}

fn int_type() -> impl Strategy<Value = ScalarType> {
    prop::sample::select(common::INT_TYPES.to_vec())
}

fn values(ty: ScalarType, n: usize) -> BoxedStrategy<Column> {
    macro_rules! v {
        ($s:expr, $var:ident) => {
            prop::collection::vec($s, n).prop_map(Column::$var).boxed()
        };
    }
    match ty {
        ScalarType::I8 => v!(any::<i8>(), I8),
        ScalarType::U8 => v!(any::<u8>(), U8),
        ScalarType::I16 => v!(any::<i16>(), I16),
        ScalarType::U16 => v!(any::<u16>(), U16),
        ScalarType::I32 => v!(any::<i32>(), I32),
        ScalarType::U32 => v!(any::<u32>(), U32),
        ScalarType::F32 => v!(any::<f32>(), F32),
        _ => v!(any::<f64>(), F64),
    }
}

fn property(rows: usize, index: usize) -> BoxedStrategy<(PropertyDef, PropertyData)> {
    let name = format!("p{index}");
    prop_oneof![
        scalar_type()
            .prop_flat_map(move |t| values(t, rows).prop_map(move |c| (t, c)))
            .prop_map({
                let name = name.clone();
                move |(t, c)| (PropertyDef::scalar(&name, t), PropertyData::Scalar(c))
            }),
        (
            int_type(),
            scalar_type(),
            prop::collection::vec(0usize..6, rows)
        )
            .prop_flat_map(|(ct, it, lens)| {
                let total = lens.iter().sum();
                (Just(ct), Just(it), Just(lens), values(it, total))
            })
            .prop_map(move |(ct, it, lens, vals)| {
                let mut offsets = vec![0u64];
                for l in &lens {
                    offsets.push(offsets.last().copied().unwrap_or(0) + *l as u64);
                }
                (
                    PropertyDef::list(&name, ct, it),
                    PropertyData::List(ListColumn::from_offsets(offsets, vals)),
                )
            }),
    ]
    .boxed()
}

fn element(index: usize) -> impl Strategy<Value = ElementData> {
    (0usize..20, 0usize..5).prop_flat_map(move |(rows, nprops)| {
        let props: Vec<_> = (0..nprops).map(|p| property(rows, p)).collect();
        props.prop_map(move |ps| {
            let (defs, data): (Vec<_>, Vec<_>) = ps.into_iter().unzip();
            ElementData {
                def: ElementDef {
                    name: format!("e{index}"),
                    count: rows as u64,
                    properties: defs,
                },
                properties: data,
            }
        })
    })
}

fn ply_data() -> impl Strategy<Value = PlyData> {
    (0usize..4, prop::collection::vec("[ -~]{0,20}", 0..3)).prop_flat_map(|(n, comments)| {
        let elems: Vec<_> = (0..n).map(element).collect();
        elems.prop_map(move |elements| {
            let mut header = Header::new(Format::Ascii);
            header.elements = elements.iter().map(|e| e.def.clone()).collect();
            header.comments = comments.iter().map(|c| c.trim_start().to_owned()).collect();
            PlyData {
                header,
                elements,
                warnings: Vec::new(),
            }
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn writer_then_reader_gives_back_the_data(data in ply_data(), f in 0usize..3) {
        let format = FORMATS[f];
        let bytes = write_bytes(&data, format);
        let back = read(&bytes, &ReadOptions::new().with_strict(true));
        prop_assert!(back.is_ok(), "{:?}", back.err());
        let back = back.unwrap_or_else(|_| unreachable!());
        prop_assert!(same(&data, &back, format == Format::Ascii));
    }
}
