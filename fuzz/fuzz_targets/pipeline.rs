//! Fuzz the whole pipeline: read, prepare (orientation, normals at a crease
//! and weighting chosen by the input), render at 32x24, info's analysis and
//! convert, written and read back. The case is shared with the stable,
//! fixed-count run in CI (crates/meshlight-pipeline/tests/fuzz_pipeline.rs);
//! put each crash found here into that test's regressions folder.
#![no_main]

#[path = "../../crates/meshlight-pipeline/tests/fuzz/case.rs"]
mod case;

libfuzzer_sys::fuzz_target!(|bytes: &[u8]| case::run(bytes));
