//! The pipeline fuzz target (`tests/fuzz/case.rs`: read, prepare, render,
//! convert) run in CI on a fixed number of inputs, on stable Rust: the
//! kept crashes (`tests/fuzz/regressions/`), the corpus's small files,
//! small structured meshes made here (faces of 0 to 8 corners, repeated
//! and out-of-range indices, NaN, huge and tiny coordinates, a closed
//! core or not, ascii and binary), then byte-level mutants of all of them
//! from a fixed seed. `MESHLIGHT_FUZZ_INPUTS` sets the count of mutants
//! (default 20,000); the same count gives the same inputs on every run.
//! A deeper search runs with cargo-fuzz on nightly (`fuzz/seed.sh
//! pipeline`); each crash it finds goes into `tests/fuzz/regressions/`.

#[path = "fuzz/case.rs"]
mod case;

use std::path::PathBuf;

use meshlight_testkit::{Rng, corpus_dir, mutant};

/// Every `.ply` under `dir` of at most `limit` bytes, by name.
fn small_files(dir: &std::path::Path, limit: u64) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "ply")
                && e.metadata().is_ok_and(|m| m.len() <= limit)
            {
                out.push((p.display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// A small mesh of strange structure, as a PLY file.
fn structured(rng: &mut Rng) -> Vec<u8> {
    let mut v: Vec<[f32; 3]> = Vec::new();
    let mut f: Vec<Vec<u32>> = Vec::new();
    if rng.below(2) == 0 {
        let (p, faces) = meshlight_testkit::unit_cube();
        v.extend(p.iter().map(|p| p.to_array()));
        f.extend(faces);
    }
    let odd = [
        f32::NAN,
        f32::INFINITY,
        3.0e38,
        -3.0e38,
        1.0e-45,
        1.0e-30,
        0.0,
    ];
    for _ in 0..rng.below(12) {
        let mut p = [0.0f32; 3];
        for c in &mut p {
            *c = if rng.below(12) == 0 {
                odd[rng.below(odd.len())]
            } else {
                (rng.below(4000) as f32 - 2000.0) / 1000.0
            };
        }
        v.push(p);
    }
    let n = v.len() as u32;
    for _ in 0..rng.below(10) {
        let mut face: Vec<u32> = Vec::new();
        for _ in 0..rng.below(9) {
            let i = match (rng.below(10), face.last()) {
                (0, Some(&last)) => last,
                (1, _) if rng.below(4) == 0 => n + rng.below(3) as u32,
                _ => rng.below(n as usize) as u32,
            };
            face.push(i);
        }
        f.push(face);
    }
    let binary = rng.below(2) == 0;
    let mut s = format!(
        "ply\nformat {} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        if binary { "binary_little_endian" } else { "ascii" },
        v.len(),
        f.len()
    )
    .into_bytes();
    for p in &v {
        if binary {
            p.iter().for_each(|c| s.extend(c.to_le_bytes()));
        } else {
            s.extend(format!("{:?} {:?} {:?}\n", p[0], p[1], p[2]).bytes());
        }
    }
    for face in &f {
        if binary {
            s.push(face.len() as u8);
            face.iter()
                .for_each(|i| s.extend((*i as i32).to_le_bytes()));
        } else {
            let t: Vec<String> = face.iter().map(u32::to_string).collect();
            s.extend(format!("{} {}\n", face.len(), t.join(" ")).bytes());
        }
    }
    s
}

/// Runs one input, naming it (and keeping it under target/) when it panics.
fn check(name: &str, bytes: &[u8]) {
    if std::panic::catch_unwind(|| case::run(bytes)).is_err() {
        let keep = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz-crash.ply");
        std::fs::write(&keep, bytes).unwrap();
        panic!(
            "{name} panicked the pipeline; the input is kept at {} (add it to tests/fuzz/regressions/)",
            keep.display()
        );
    }
}

#[test]
fn the_pipeline_answers_every_input() {
    let regressions = small_files(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/regressions"),
        1 << 20,
    );
    assert!(!regressions.is_empty(), "the kept crashes are missing");
    let mut seeds = regressions;
    seeds.extend(small_files(&corpus_dir(), 16 << 10));
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for k in 0..200 {
        seeds.push((format!("structured mesh {k}"), structured(&mut rng)));
    }
    for (name, bytes) in &seeds {
        check(name, bytes);
    }
    let count: usize = std::env::var("MESHLIGHT_FUZZ_INPUTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    for k in 0..count {
        let (name, seed) = &seeds[rng.below(seeds.len())];
        let other = &seeds[rng.below(seeds.len())].1;
        let m = mutant(&mut rng, seed, other);
        check(&format!("mutant {k} of {name}"), &m);
    }
}
