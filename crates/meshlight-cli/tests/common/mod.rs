//! Helpers shared by the CLI tests.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `meshlight` binary.
pub fn meshlight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .args(args)
        .output()
        .expect("run meshlight")
}

/// A file of the corpus (`$MESHLIGHT_CORPUS`, else `../shared/corpus`), which must exist.
pub fn corpus(file: &str) -> PathBuf {
    let dir = std::env::var_os("MESHLIGHT_CORPUS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/corpus")
        });
    let path = dir.join(file);
    assert!(
        path.is_file(),
        "corpus file missing: {} (see .ci/run)",
        path.display()
    );
    path
}
