#!/usr/bin/env bash
# Sustained load: the virtual board through a pseudo-terminal into `trifuse run`
# (record to a bag, no DDS), 10 minutes of data per rate, time-compressed. Prints frames
# lost, peak RSS at start and end, and CPU time per frame, as a markdown table.
# Usage: scripts/soak.sh [SECONDS_OF_DATA] [SPEED]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-600}
speed=${2:-10}
cargo build --release --quiet
bin=$PWD/target/release/trifuse
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

rss_kib() { awk '/^VmRSS/ {print $2}' "/proc/$1/status"; }
hwm_kib() { awk '/^VmHWM/ {print $2}' "/proc/$1/status"; }
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }

echo "| frame rate (frames/s) | data (s) | frames sent | frames received | lost | CRC errors | RSS after 5 s (MiB) | RSS at end (MiB) | peak RSS (MiB) | CPU per frame (us) |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for rate in 819.2 1123.9; do
  "$bin" sim --pty --scenario seed_tilt --duration "$secs" --speed "$speed" --frame-rate "$rate" \
    >"$work/pty" 2>"$work/sim.err" &
  sim=$!
  while [ ! -s "$work/pty" ]; do sleep 0.05; done
  port=$(head -1 "$work/pty")
  "$bin" run --no-publish --port "$port" --record "$work/soak.mcap" 2>"$work/run.err" &
  run=$!
  sleep 5
  rss_start=$(rss_kib $run)
  wait $sim
  sleep 1
  rss_end=$(rss_kib $run); hwm=$(hwm_kib $run); ticks=$(cpu_ticks $run)
  kill -INT $run; wait $run
  sent=$(awk '/frames sent/ {print $2}' "$work/sim.err")
  read -r got lost crc < <(awk '/frames,/ {print $2, $4, $6}' "$work/run.err")
  hz=$(getconf CLK_TCK)
  awk -v r="$rate" -v s="$secs" -v sent="$sent" -v got="$got" -v lost="$lost" -v crc="$crc" \
      -v a="$rss_start" -v b="$rss_end" -v h="$hwm" -v t="$ticks" -v hz="$hz" \
      'BEGIN { printf "| %s | %s | %s | %s | %s | %s | %.1f | %.1f | %.1f | %.2f |\n", r, s, sent, got, lost, crc, a/1024, b/1024, h/1024, t/hz/got*1e6 }'
  rm -f "$work/soak.mcap" "$work/pty"
done
