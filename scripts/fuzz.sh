#!/usr/bin/env bash
# Coverage-guided fuzzing (libFuzzer through cargo-fuzz, `-s none`: stable Rust, no
# sanitizer, SanitizerCoverage only) of every parser of outside input: the wire decoder,
# the bag reader/info/recover, the parameter file, --ros-args, the calibration file and
# the trial CSV. Targets: fuzz/fuzz_targets/. Seeds come from the golden vectors, small
# recordings of the virtual board, the head of each library bag, config/ and the
# BROAD excerpts; libFuzzer keeps what it finds in fuzz/corpus/<target> (not committed).
# A crash or a timeout fails the run; the input is kept in fuzz/artifacts/<target>/.
# Prints a table of runs and coverage per target.
# Usage: scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]   (default 600 s, all targets)
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-600}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(decoder bag params ros_args calibration trial)

command -v cargo-fuzz >/dev/null || cargo install --locked cargo-fuzz@0.13.2

seed() { # seed TARGET NAME < bytes
  mkdir -p "fuzz/corpus/$1"
  cat >"fuzz/corpus/$1/seed-$2"
}

# --- Seed corpora -----------------------------------------------------------------------
cargo build --release --quiet --bin trifuse
tf=target/release/trifuse
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Decoder: each golden vector (the first byte of an input is the split length), and a
# short clean and a corrupted stream of the virtual board.
python3 - "$tmp" <<'PY'
import pathlib, sys
out = pathlib.Path(sys.argv[1])
# v1 and v2 (data frames, replies; commands too: the board side's bytes in a host stream
# must be refused like any garbage).
wires = [bytes.fromhex(l[5:]) for f in ("golden_v1.txt", "golden_v2.txt")
         for l in open(f"firmware/protocol/{f}") if l.startswith("wire ")]
for i, w in enumerate(wires):
    (out / f"golden{i}.bin").write_bytes(bytes([7]) + w)
(out / "golden-all.bin").write_bytes(bytes([2]) + b"".join(wires))
PY
for f in "$tmp"/golden*.bin; do seed decoder "$(basename "$f" .bin)" <"$f"; done
"$tf" sim --duration 0.05 --out "$tmp/clean.bin" 2>/dev/null
"$tf" sim --duration 0.05 --corrupt --out "$tmp/corrupt.bin" 2>/dev/null
{ printf '\x1f'; cat "$tmp/clean.bin"; } | seed decoder clean
{ printf '\x03'; cat "$tmp/corrupt.bin"; } | seed decoder corrupt
# Bags: two short recordings (a file, one with parameters stored), and the head of each
# library bag (a truncated real bag).
# (Too short to score an orientation, so demo exits 1; the bags are complete.)
"$tf" demo --no-publish --duration 0.2 --speed 0 --record "$tmp/a.mcap" >/dev/null 2>&1 || true
"$tf" demo --no-publish --duration 0.1 --speed 0 --scenario shaking --record "$tmp/b.mcap" >/dev/null 2>&1 || true
[ -s "$tmp/a.mcap" ] && [ -s "$tmp/b.mcap" ] || { echo "fuzz.sh: the seed bags were not written" >&2; exit 1; }
seed bag demo <"$tmp/a.mcap"
seed bag shaking <"$tmp/b.mcap"
for b in bags/*/; do
  head -c 32768 "$b"/*.mcap | seed bag "head-$(basename "$b")"
done
# Parameter files and calibration files.
seed params trifuse <config/trifuse.yaml
printf '/**:\n  ros__parameters:\n    filter: complementary\n    rate_hz: 819.2\n    mag_soft_iron: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\n    qos_overrides./imu/data.publisher.depth: 5\n' | seed params small
printf 'trifuse:\n  ros__parameters:\n    port: /dev/ttyUSB0\n    baud: 460800\n    no_publish: true\n' | seed params node
printf 'trifuse_calibration: 1\ngyro_offset_rad_s: [0.001, -0.002, 0.0005]\nmag_hard_iron_t: [1.0e-6, 0.0, -2.0e-6]\nmag_soft_iron: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\n' | seed calibration full
printf 'trifuse_calibration: 1\n' | seed calibration empty
# --ros-args lists (arguments separated by NUL), as launch_ros builds them.
printf -- '--ros-args\0-r\0__node:=imu\0-r\0__ns:=/robot\0--params-file\0/tmp/p.yaml\0-p\0filter:=kalman' | seed ros_args launch
printf -- '--ros-args\0--log-level\0debug\0--log-level\0trifuse:=warn\0-e\0/x\0--disable-rosout-logs\0-r\0trifuse:imu/data:=/a\0--' | seed ros_args logs
# Trials: the first rows of each BROAD excerpt.
for t in tests/data/broad/*.csv.gz; do
  (zcat "$t" 2>/dev/null || true) | head -n 60 | seed trial "$(basename "$t" .csv.gz)"
done

# --- Build and run ----------------------------------------------------------------------
cargo fuzz build -s none
max_len() { case $1 in bag) echo 65536 ;; decoder) echo 8192 ;; *) echo 4096 ;; esac; }
rows=()
status=0
for t in "${targets[@]}"; do
  log="$tmp/$t.log"
  mkdir -p "fuzz/artifacts/$t"
  set +e
  cargo fuzz run -s none "$t" "fuzz/corpus/$t" -- \
    -max_total_time="$secs" -max_len="$(max_len "$t")" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="fuzz/artifacts/$t/" >"$log" 2>&1
  rc=$?
  set -e
  runs=$(grep -oE '^stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  last=$(grep -E '#[0-9]+.*cov: ' "$log" | tail -1)
  cov=$(echo "$last" | grep -oE 'cov: [0-9]+' | grep -oE '[0-9]+' || echo 0)
  ft=$(echo "$last" | grep -oE 'ft: [0-9]+' | grep -oE '[0-9]+' || echo 0)
  corp=$(echo "$last" | grep -oE 'corp: [0-9]+' | grep -oE '[0-9]+' || echo 0)
  crashes=$(find "fuzz/artifacts/$t" -type f | wc -l)
  if ((rc != 0)); then
    status=1
    echo "== fuzz $t FAILED (rc $rc); the last lines of its log:" >&2
    tail -n 30 "$log" >&2
  fi
  rows+=("| $t | $secs | $runs | $((runs / (secs > 0 ? secs : 1))) | $cov | $ft | $corp | $crashes |")
done
echo "| target | seconds | executions | exec/s | coverage (edges) | features | corpus | crashes |"
echo "|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
echo "fuzz: ${#targets[@]} targets, $secs s each: $([ $status = 0 ] && echo '0 crashes' || echo FAILED)"
exit $status
