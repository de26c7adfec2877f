//! Helpers shared by the mesh tests.

#![allow(dead_code)]

#[allow(unused_imports)] // not every test file reads the corpus
pub use meshlight_testkit::corpus_dir;
