//! assimp's own OBJ, STL, OFF and glTF test files (Debian's
//! `assimp-testmodels`) against the
//! verdicts in `testdata/formats/assimp.tsv`: each file loads with the
//! triangle count trimesh gives it (an independent reader), or is refused
//! with the reason the manifest names. A panic, or any change of verdict,
//! fails the test. `scripts/formats-manifest.py` writes the manifest.

use std::path::{Path, PathBuf};

use meshlight_formats::{beside, read_mesh};
use meshlight_ply::ReadOptions;

/// The models folder: `MESHLIGHT_ASSIMP`, or where the Debian package puts it.
fn root() -> PathBuf {
    let dir = std::env::var_os("MESHLIGHT_ASSIMP")
        .map_or_else(|| PathBuf::from("/usr/share/assimp/models"), PathBuf::from);
    assert!(
        dir.join("OBJ/spider.obj").is_file(),
        "assimp's test models are missing from {} (apt-get install assimp-testmodels, or set MESHLIGHT_ASSIMP); the corpus test cannot run",
        dir.display()
    );
    dir
}

#[test]
fn every_file_keeps_its_verdict() {
    let root = root();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/formats/assimp.tsv");
    let text = std::fs::read_to_string(&manifest).expect("manifest");
    let mut checked = 0;
    let mut failures = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
    {
        let cols: Vec<&str> = line.split('\t').collect();
        let (rel, verdict, triangles, reference, reason) = (
            cols[0],
            cols[1],
            cols[2],
            cols[3],
            cols.get(4).copied().unwrap_or(""),
        );
        let path = root.join(rel);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let side = beside(&path);
        let name = path.display().to_string();
        let got =
            std::panic::catch_unwind(|| read_mesh(&bytes, Some(&name), &side, &ReadOptions::new()));
        checked += 1;
        match (verdict, got) {
            (_, Err(_)) => failures.push(format!("{rel}: panicked")),
            ("load", Ok(Ok(l))) => {
                let n = l.mesh.triangle_count().to_string();
                if n != triangles {
                    failures.push(format!(
                        "{rel}: {n} triangles, the manifest says {triangles}"
                    ));
                }
                // The reference's count is its first word ("46 by hand: ...").
                let reference = reference.split_whitespace().next().unwrap_or("");
                if reference.parse::<u64>().is_ok() && n != reference {
                    failures.push(format!("{rel}: {n} triangles, trimesh reads {reference}"));
                }
            }
            ("load", Ok(Err(e))) => {
                failures.push(format!("{rel}: refused ({e}), the manifest says it loads"))
            }
            ("refuse", Ok(Ok(_))) => failures.push(format!(
                "{rel}: loads, the manifest says it is refused ({reason})"
            )),
            ("refuse", Ok(Err(e))) => {
                let msg = e.to_string();
                if !msg.contains(reason) || !msg.contains(&name) {
                    failures.push(format!("{rel}: refused with `{msg}`, not `{reason}`"));
                }
            }
            (v, _) => failures.push(format!("{rel}: unknown verdict {v}")),
        }
    }
    assert!(checked >= 90, "only {checked} files in the manifest");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
