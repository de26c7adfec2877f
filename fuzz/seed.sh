#!/usr/bin/env bash
# Seeds fuzz/corpus/read with the small files of ../shared/corpus and runs the fuzzer.
# Usage: bash fuzz/seed.sh [SECONDS]   (needs a nightly toolchain and cargo-fuzz)
set -euo pipefail
cd "$(dirname "$0")"
mkdir -p corpus/read
find ../../shared/corpus -name '*.ply' -size -64k -exec cp -n {} corpus/read/ \;
cargo +nightly fuzz run read corpus/read -- -max_total_time="${1:-300}" -max_len=65536 -jobs=2 -workers=2
