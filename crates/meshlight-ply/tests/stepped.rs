//! `SteppedRead` (a body read a slice at a time, for the browser) against
//! `read_mesh` (the whole body at once): on every corpus file, good and
//! malformed, and at several step sizes, the same mesh, the same warnings
//! and the same error, to the letter.

mod common;

use meshlight_ply::{Error, PlyMesh, ReadOptions, SteppedRead, Warning, read_mesh};

type Outcome = Result<(PlyMesh, Vec<Warning>), String>;

fn whole(bytes: &[u8], strict: bool) -> Outcome {
    read_mesh(bytes, &ReadOptions::new().with_strict(strict))
        .map(|(_, m, w)| (m, w))
        .map_err(|e| e.to_string())
}

/// The stepped read, and how many steps it took.
fn stepped(bytes: &[u8], strict: bool, budget: usize) -> (Outcome, usize) {
    let mut steps = 0;
    let mut run = || -> Result<(PlyMesh, Vec<Warning>), Error> {
        let mut read = SteppedRead::new(bytes, &ReadOptions::new().with_strict(strict))?;
        loop {
            steps += 1;
            let (done, total) = read.progress(bytes);
            assert!(done <= total, "progress {done} of {total}");
            if read.step(bytes, budget)? {
                break;
            }
        }
        let (_, m, w) = read.finish(bytes)?;
        Ok((m, w))
    };
    let r = run().map_err(|e| e.to_string());
    (r, steps)
}

/// Meshes compared by their debug text, so that NaN positions compare equal.
fn same(a: &Outcome, b: &Outcome) -> bool {
    match (a, b) {
        (Ok((m, w)), Ok((n, v))) => w == v && format!("{m:?}") == format!("{n:?}"),
        (Err(a), Err(b)) => a == b,
        _ => false,
    }
}

#[test]
fn every_corpus_file_reads_the_same_in_steps_as_whole() {
    let dir = common::corpus_dir();
    let mut files: Vec<_> = walk(&dir);
    files.sort();
    assert!(files.len() > 200, "{} corpus files", files.len());
    let (mut many_steps, mut errors) = (0, 0);
    for path in &files {
        let bytes = std::fs::read(path).expect("corpus file");
        for strict in [false, true] {
            let want = whole(&bytes, strict);
            errors += usize::from(want.is_err());
            for budget in [1, 100, 4096, usize::MAX] {
                if budget == 1 && bytes.len() > 100_000 {
                    continue; // a row a step: slow in a debug build
                }
                let (got, steps) = stepped(&bytes, strict, budget);
                assert!(
                    same(&want, &got),
                    "{} (strict {strict}, {budget} bytes a step): whole {:?}, stepped {:?}",
                    path.display(),
                    want.as_ref().map(|m| m.0.positions.len()),
                    got.as_ref().map(|m| m.0.positions.len()),
                );
                if budget == 4096 && steps > 3 {
                    many_steps += 1;
                }
            }
        }
    }
    // The comparison means something: many files took many steps, and the
    // malformed ones failed (the same way) in both.
    assert!(
        many_steps > 40,
        "{many_steps} files read in more than 3 steps"
    );
    assert!(errors > 100, "{errors} failed reads");
}

#[test]
fn a_step_reads_about_its_budget() {
    // 1000 binary vertices of 12 bytes: 120-byte steps are ten rows each.
    let mut file = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000\n\
        property float x\nproperty float y\nproperty float z\nend_header\n"
        .to_vec();
    for i in 0..3000 {
        file.extend_from_slice(&(i as f32).to_le_bytes());
    }
    let mut read = SteppedRead::new(&file, &ReadOptions::new()).expect("header");
    let mut seen = Vec::new();
    while !read.step(&file, 120).expect("step") {
        seen.push(read.progress(&file).0);
    }
    assert_eq!(seen.len(), 99, "steps before the last");
    assert!(
        seen.iter()
            .enumerate()
            .all(|(k, &d)| d == 120 * (k as u64 + 1))
    );
    let (_, mesh, _) = read.finish(&file).expect("mesh");
    assert_eq!(mesh.positions[999], [2997.0, 2998.0, 2999.0]);
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).expect("corpus dir") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else if p.extension().is_some_and(|x| x == "ply") {
            out.push(p);
        }
    }
    out
}

#[test]
fn an_error_deep_in_a_binary_element_names_its_row_in_the_file() {
    // 3 vertices, then 100 faces of `list int int`; face 70's count is -1.
    let mut file = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n\
        property float x\nproperty float y\nproperty float z\n\
        element face 100\nproperty list int int vertex_indices\nend_header\n"
        .to_vec();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        file.extend_from_slice(&v.to_le_bytes());
    }
    for f in 0..100 {
        let n: i32 = if f == 70 { -1 } else { 3 };
        for x in [n, 0, 1, 2] {
            file.extend_from_slice(&x.to_le_bytes());
        }
    }
    let want = whole(&file, false).expect_err("a negative list count");
    assert!(want.contains("row 70"), "{want}");
    for budget in [1, 50, 100, 1000] {
        let (got, steps) = stepped(&file, false, budget);
        assert!(steps > 1 || budget == 1000, "{budget}: {steps} steps");
        assert_eq!(got.expect_err("stepped"), want, "{budget} bytes a step");
    }
}
