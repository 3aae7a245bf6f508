#!/usr/bin/env bash
# Cost as work grows (issue 26.5), in a private network namespace (DDS multicast stays
# on its loopback):
# - N boards on one host, N = 1, 2, 4, 8: N virtual boards (`trifuse sim --pty`, real
#   time, 819.2 frames/s) and N nodes (`trifuse run`, each in its own namespace
#   /boardK, publishing on DDS with no subscriber); each node's CPU over the same 20 s
#   window and its RSS at the end of it, from /proc.
# - replay time for 1, 10 and 100 minutes of recorded data (`trifuse replay`, one core,
#   the whole process: reading the bag included), and its peak RSS.
# Prints two markdown tables. About 4 minutes; `scripts/bench.sh` includes it.
# Usage: scripts/scale.sh [--replay-only]
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${TRIFUSE_IN_NETNS:-}" != 1 ]; then
  exec unshare -n env TRIFUSE_IN_NETNS=1 sh -c 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@"' "$0" "$@"
fi
exec 3>&1 1>&2
cargo build --release --quiet --features zenoh,security --bin trifuse
bin=$PWD/target/release/trifuse
work=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$work"' EXIT
tck=$(getconf CLK_TCK)
cpu_ticks() { awk '{ sub(/^.*\) /, ""); split($0, f, " "); print f[12] + f[13] }' "/proc/$1/stat"; }
rss_kib() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status"; }

boards=(1 2 4 8)
[ "${1:-}" = --replay-only ] && boards=()
echo "| boards (one node each) | CPU per node, % of one core | all nodes | RSS per node | all nodes |" >"$work/boards.md"
echo "|---|---|---|---|---|" >>"$work/boards.md"
for n in "${boards[@]}"; do
  echo "scale: $n boards"
  nodes=()
  for k in $(seq 1 "$n"); do
    "$bin" sim --pty --duration 40 --seed "$k" >"$work/sim$k.out" 2>/dev/null &
    pids+=($!)
  done
  for k in $(seq 1 "$n"); do
    for _ in $(seq 50); do [ -s "$work/sim$k.out" ] && break; sleep 0.1; done
    pty=$(head -1 "$work/sim$k.out")
    "$bin" run --port "$pty" --ros-args -r __ns:=/board$k >/dev/null 2>&1 &
    nodes+=($!); pids+=($!)
  done
  sleep 8
  declare -A c0=()
  for p in "${nodes[@]}"; do c0[$p]=$(cpu_ticks "$p"); done
  t0=$(date +%s.%N)
  sleep 20
  t1=$(date +%s.%N)
  total_cpu=0; total_rss=0
  for p in "${nodes[@]}"; do
    c=$(( $(cpu_ticks "$p") - ${c0[$p]} ))
    total_cpu=$((total_cpu + c))
    total_rss=$((total_rss + $(rss_kib "$p")))
  done
  unset c0
  kill "${pids[@]}" 2>/dev/null || true
  wait 2>/dev/null || true
  pids=()
  awk -v n="$n" -v c="$total_cpu" -v r="$total_rss" -v t0="$t0" -v t1="$t1" -v tck="$tck" 'BEGIN {
    pct = c / tck / (t1 - t0) * 100
    printf "| %d | %.2f %% | %.2f %% | %.1f MiB | %.1f MiB |\n", n, pct / n, pct, r / n / 1024, r / 1024 }' >>"$work/boards.md"
done

echo "| replay of | frames | time (whole process, one core) | frames/s | peak RSS |" >"$work/replay.md"
echo "|---|---|---|---|---|" >>"$work/replay.md"
for m in 1 10 100; do
  echo "scale: replay of $m min"
  "$bin" demo --no-publish --speed 0 --duration $((m * 60)) --scenario seed_tilt --seed 3 \
    --record "$work/r$m" >/dev/null 2>&1
  /usr/bin/time -f "%e %M" -o "$work/time$m" taskset -c 0 "$bin" replay "$work/r$m" >/dev/null 2>&1
  read -r secs kib <"$work/time$m"
  awk -v m="$m" -v s="$secs" -v k="$kib" 'BEGIN {
    f = m * 60 * 819.2
    printf "| %d min | %d | %.2f s | %.0f | %.0f MiB |\n", m, f, s, f / s, k / 1024 }' >>"$work/replay.md"
  rm -rf "${work:?}/r$m"
done
{
  echo
  echo "## Cost as work grows (\`scripts/scale.sh\`)"
  echo
  echo "N virtual boards (\`trifuse sim --pty\`, real time) and N nodes (\`trifuse run\`, one"
  echo "process each, publishing on DDS in namespaces /board1 ... /boardN, no subscriber), on"
  echo "this $(nproc)-core machine; CPU over the same 20 s, RSS at its end (the boards' own"
  echo "processes are not counted):"
  echo
  cat "$work/boards.md"
  echo
  echo "Replay (\`trifuse replay\`, one core, no recording), the whole process: reading the"
  echo "bag, decoding, fusing, comparing with the recorded outputs:"
  echo
  cat "$work/replay.md"
} >&3
