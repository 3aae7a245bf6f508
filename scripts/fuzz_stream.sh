#!/usr/bin/env bash
# Long randomised robustness run of the decoder and the frame-to-sample path
# (trifuse::testkit::stream_case): bit flips, truncations, garbage, duplicated and
# reordered frames, counter wrap-around, rail values. Default: ten million cases.
# Usage: scripts/fuzz_stream.sh [CASES] [FRAMES_PER_CASE]
# (The coverage-guided fuzzers are scripts/fuzz.sh.)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release --quiet --example fuzz_stream -- "${1:-10000000}" "${2:-8}"
