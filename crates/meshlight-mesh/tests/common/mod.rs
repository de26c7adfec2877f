//! Helpers shared by the mesh tests.

#![allow(dead_code)]

/// The PLY corpus folder (`$MESHLIGHT_CORPUS`, else `../shared/corpus`); it must exist.
pub fn corpus_dir() -> std::path::PathBuf {
    let dir = std::env::var_os("MESHLIGHT_CORPUS")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/corpus")
        });
    assert!(
        dir.join("MANIFEST.tsv").is_file(),
        "the PLY corpus is missing: expected {}/MANIFEST.tsv (set MESHLIGHT_CORPUS; see .ci/run)",
        dir.display()
    );
    dir
}
