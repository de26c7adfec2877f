//! The OBJ, STL, OFF and glTF readers and the writers answer every input
//! without a panic (issue 39, item 5): the small files of assimp's test
//! models, inputs of odd structure made here (a binary STL whose header
//! starts with "solid", several ascii solids, every OFF keyword, OBJ with
//! negative and out-of-range indices, a glTF with a data URI), then
//! byte-level mutants of all of them from a fixed seed. Each mesh read is
//! written as OBJ (with its MTL), binary and ascii STL and OFF, and each
//! of those read back. `MESHLIGHT_FUZZ_INPUTS` sets the count of mutants
//! (default 200,000); the same count gives the same inputs on every run.
//! A crash found is kept in `tests/fuzz_regressions/`, named with the
//! extension its format is guessed by.

use std::path::{Path, PathBuf};

use meshlight_formats::{Format, Mtl, WriteOptions, read_mesh, write_mesh};
use meshlight_ply::ReadOptions;
use meshlight_testkit::{Rng, mutant};

/// Every OBJ, STL, OFF, glTF and GLB file of at most `limit` bytes under
/// `dir`, by path.
fn small_models(dir: &Path, limit: u64) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let ext = p
                .extension()
                .map(|x| x.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            if p.is_dir() {
                todo.push(p);
            } else if ["obj", "stl", "off", "gltf", "glb"].contains(&ext.as_str())
                && e.metadata().is_ok_and(|m| m.len() <= limit)
            {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    out
}

/// Inputs of odd structure, each with the name its format is guessed by.
fn made() -> Vec<(PathBuf, Vec<u8>)> {
    let mut out: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut stl = b"solid but binary".to_vec();
    stl.resize(80, b' ');
    stl.extend(2u32.to_le_bytes());
    for f in 0..2u32 {
        stl.extend([0u8; 12]);
        for c in 0..9u32 {
            stl.extend(((f + c) as f32).to_le_bytes());
        }
        stl.extend((0x8000u16 | 0x7c00).to_le_bytes());
    }
    out.push(("solid.stl".into(), stl));
    out.push((
        "solids.stl".into(),
        b"  solid a\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 1 0\n endloop\n endfacet\nendsolid a\nsolid empty\nendsolid empty\nsolid b\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\nendsolid\n"
            .to_vec(),
    ));
    for (name, text) in [
        (
            "a.off",
            "OFF\n# a comment\n\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n4 0 1 2 3 255 0 0\n",
        ),
        (
            "c.off",
            "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n",
        ),
        (
            "n.off",
            "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n",
        ),
        ("4.off", "4OFF\n3 1 0\n0 0 0 1\n1 0 0 1\n0 1 0 2\n3 0 1 2\n"),
        (
            "st.off",
            "STOFF\n3 1 0\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n",
        ),
        (
            "neg.obj",
            "o a\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\nvt 0 0\nvt 1 1\nvn 0 0 1\nf -4/1/1 -3/2/1 -2/1/1 -1/2/1\ng b\nf 1 2 9\nf 1//1 2//1 3//1\nl 1 2\n",
        ),
        (
            "tri.gltf",
            r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0,"children":[1]},{"mesh":0,"translation":[1,0,0]}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],"buffers":[{"byteLength":44,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIAAAA="}]}"#,
        ),
    ] {
        out.push((name.into(), text.as_bytes().to_vec()));
    }
    out
}

/// Reads `bytes` as the file `path` (its side files read beside it), then
/// writes what it read in every format and reads each back. Errors are
/// fine answers; a panic fails the test. Whether the read succeeded.
fn run(path: &Path, bytes: &[u8]) -> bool {
    let name = path.to_string_lossy().into_owned();
    let side = meshlight_formats::beside(path);
    let opts = ReadOptions::new();
    let Ok(l) = read_mesh(bytes, Some(&name), &side, &opts) else {
        return false;
    };
    let textures: Vec<String> = (0..l.mesh.textures.images.len())
        .map(|k| format!("t{k}.png"))
        .collect();
    for (format, ascii, ext) in [
        (Format::Obj, false, "obj"),
        (Format::Stl, false, "stl"),
        (Format::Stl, true, "stl"),
        (Format::Off, false, "off"),
    ] {
        let mut out = Vec::new();
        let mut mtl = Vec::new();
        let side_out = (format == Format::Obj).then_some(Mtl {
            name: "out.mtl",
            out: &mut mtl,
            textures: &textures,
        });
        write_mesh(&l.mesh, WriteOptions { format, ascii }, &mut out, side_out)
            .expect("writing to memory");
        let back_name = format!("out.{ext}");
        let _ = read_mesh(
            &out,
            Some(&back_name),
            &meshlight_formats::no_side_files,
            &opts,
        );
    }
    for img in &l.mesh.textures.images {
        let _ = meshlight_formats::texture::png_v_up(img);
    }
    true
}

fn check(path: &Path, bytes: &[u8], what: &str) -> bool {
    let r = std::panic::catch_unwind(|| run(path, bytes));
    if r.is_err() {
        let keep = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!(
            "formats-crash.{}",
            path.extension()
                .map_or("bin".into(), |x| x.to_string_lossy())
        ));
        std::fs::write(&keep, bytes).unwrap();
        panic!(
            "{what} ({}) panicked a reader or writer; the input is kept at {}",
            path.display(),
            keep.display()
        );
    }
    r.unwrap_or(false)
}

#[test]
fn the_readers_and_writers_answer_every_input() {
    let models =
        std::env::var("MESHLIGHT_ASSIMP").unwrap_or_else(|_| "/usr/share/assimp/models".into());
    let mut seeds = Vec::new();
    for sub in ["OBJ", "STL", "OFF", "glTF2"] {
        let dir = Path::new(&models).join(sub);
        assert!(
            dir.is_dir(),
            "assimp's test models are missing ({}; apt install assimp-testmodels, or set MESHLIGHT_ASSIMP)",
            dir.display()
        );
        seeds.extend(small_models(&dir, 32 << 10));
    }
    assert!(seeds.len() > 40, "only {} small models found", seeds.len());
    seeds.extend(made());
    // The crashes found so far, kept (with the name their format is
    // guessed by).
    let kept = small_models(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions"),
        1 << 20,
    );
    assert!(!kept.is_empty(), "the kept crashes are missing");
    seeds.extend(kept);
    let read = seeds.iter().filter(|(p, b)| check(p, b, "a seed")).count();
    assert!(
        read * 2 > seeds.len(),
        "most seeds read: {read} of {}",
        seeds.len()
    );
    let count: usize = std::env::var("MESHLIGHT_FUZZ_INPUTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200_000);
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut read = 0;
    for k in 0..count {
        let (path, seed) = &seeds[rng.below(seeds.len())];
        let other = &seeds[rng.below(seeds.len())].1;
        let m = mutant(&mut rng, seed, other);
        read += usize::from(check(path, &m, &format!("mutant {k}")));
    }
    // The mutants reach past the first checks: many still read.
    assert!(read * 20 > count, "{read} of {count} mutants read");
}
