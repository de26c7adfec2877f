#!/usr/bin/env bash
# Seeds fuzz/corpus/TARGET with the small files of ../shared/corpus (and,
# for the pipeline, its kept crashes) and runs the fuzzer.
# Usage: bash fuzz/seed.sh [SECONDS] [TARGET]   TARGET: read (default) or pipeline
# (needs a nightly toolchain and cargo-fuzz). CI runs the pipeline case on
# stable for a fixed count instead: crates/meshlight-pipeline/tests/fuzz_pipeline.rs.
set -euo pipefail
cd "$(dirname "$0")"
target="${2:-read}"
mkdir -p "corpus/$target"
find ../../shared/corpus -name '*.ply' -size -64k -exec cp -n {} "corpus/$target/" \;
if [ "$target" = pipeline ]; then
    cp -n ../crates/meshlight-pipeline/tests/fuzz/regressions/*.ply "corpus/$target/"
fi
cargo +nightly fuzz run "$target" "corpus/$target" -- -max_total_time="${1:-300}" -max_len=65536 -jobs=2 -workers=2
