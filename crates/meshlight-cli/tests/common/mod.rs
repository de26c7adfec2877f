//! Helpers shared by the CLI tests.

#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs the `meshlight` binary.
pub fn meshlight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_meshlight"))
        .args(args)
        .output()
        .expect("run meshlight")
}

// Each test file uses some of them.
#[allow(unused_imports)]
pub use meshlight_testkit::{
    assert_same_picture, compare_covered, corpus, mean_abs_diff, read_png,
};
