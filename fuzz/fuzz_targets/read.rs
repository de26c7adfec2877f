//! Fuzz the PLY reader: no input may panic, and the reader's strategies and
//! modes must agree with each other and with the writer.
#![no_main]

use libfuzzer_sys::fuzz_target;
use meshlight_ply::{Format, Parallel, ReadOptions, read, read_mesh, write};

fuzz_target!(|bytes: &[u8]| {
    let seq = read(bytes, &ReadOptions::new().with_parallel(Parallel::Never));
    let par = read(bytes, &ReadOptions::new().with_parallel(Parallel::Always));
    match (&seq, &par) {
        (Ok(a), Ok(b)) => {
            assert!(same(a, b) && a.header.format == b.header.format, "sequential and parallel reads differ");
            assert_eq!(a.warnings, b.warnings, "sequential and parallel warnings differ");
        }
        (Err(a), Err(b)) => assert_eq!(a, b, "sequential and parallel errors differ"),
        _ => panic!("sequential {:?} vs parallel {:?}", seq.as_ref().err(), par.as_ref().err()),
    }
    let strict = read(bytes, &ReadOptions::new().with_strict(true));
    if let Ok(data) = &seq {
        assert_eq!(strict.is_ok(), data.warnings.is_empty(), "strict verdict must follow the warnings");
        // Whatever we read, we can write, and binary rewrites read back the same.
        let mut out = Vec::new();
        if write(data, Format::BinaryBigEndian, &mut out).is_ok() {
            let back = read(&out, &ReadOptions::new()).expect("our own binary output reads back");
            assert!(same(data, &back), "binary round trip differs");
        }
        let _ = read_mesh(bytes, &ReadOptions::new());
    } else {
        assert!(strict.is_err(), "strict accepted what lenient rejected");
    }
});

/// Equal elements, comments and obj_info (NaNs compare equal through their debug text).
fn same(a: &meshlight_ply::PlyData, b: &meshlight_ply::PlyData) -> bool {
    format!("{:?}", a.elements) == format!("{:?}", b.elements)
        && a.header.elements == b.header.elements
        && a.header.comments == b.header.comments
        && a.header.obj_info == b.header.obj_info
}
