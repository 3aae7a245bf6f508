#!/usr/bin/env bash
# A stalled reliable reader must not change the other readers' loss or latency (issue:
# a ROS 2 citizen). Runs `trifuse demo` twice for SECONDS in a private network namespace
# with two reliable keep-last-10 readers (Cyclone DDS Python, Fast DDS C++): once alone,
# once with a third reliable reader that takes nothing for the whole run. Prints each
# run's loss and latency table (tests/peers/qos_figures.py).
# Usage: scripts/bench_qos.sh [SECONDS]   (default 10; needs what scripts/test.sh installs)
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-10}
if [ "${TRIFUSE_IN_NETNS:-}" != 1 ]; then
  exec unshare -n env TRIFUSE_IN_NETNS=1 sh -c 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$0" "$@"' "$0" "$@"
fi
py=${TRIFUSE_PYTHON:-$PWD/.venv/bin/python}
cargo build --release --quiet --bin trifuse
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
g++ -std=c++17 -O1 tests/peers/fastdds_sub.cpp -lfastrtps -lfastcdr -o "$work/fastdds_sub"
wait_ready() { # file
  for _ in $(seq 100); do grep -q ready "$1" 2>/dev/null && return 0; sleep 0.1; done
  echo "bench_qos: a reader did not start ($1)" >&2; exit 1
}
run() { # label, with_stall
  local d="$work/$1"; mkdir -p "$d"
  local listen=$((secs + 8))
  (cd tests/peers && "$py" cyclone_sub.py "$d/cyclone.jsonl" "$listen" --qos reliable10 >"$d/c.out") &
  "$work/fastdds_sub" "$d/fastdds.jsonl" "$listen" reliable10 >"$d/f.out" &
  wait_ready "$d/c.out"; wait_ready "$d/f.out"
  if [ "$2" = 1 ]; then
    (cd tests/peers && "$py" cyclone_sub.py "$d/stall.jsonl" "$listen" --qos stall >"$d/s.out") &
    wait_ready "$d/s.out"
  fi
  target/release/trifuse demo --duration "$secs" --record "$d/demo.mcap" >/dev/null 2>"$d/demo.err"
  wait
  echo "### $1"
  echo
  "$py" tests/peers/qos_figures.py "$d/demo.mcap" "Cyclone reliable10=$d/cyclone.jsonl" "Fast DDS reliable10=$d/fastdds.jsonl"
  echo
}
run "two reliable readers" 0
run "the same with a third, stalled reliable reader (takes nothing)" 1
