#!/usr/bin/env bash
# The full BROAD evaluation that docs/fusion.md quotes: every filter the node offers, 9D and
# 6D, over every trial in DIR (default: ../shared/data/broad, the reference copy beside the
# repository; the tests carry excerpts in tests/data/broad instead).
# Usage: scripts/eval_broad.sh [DIR]
# Prints one markdown table per filter and mode (trifuse eval's table), then a summary.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-../shared/data/broad}
shopt -s nullglob
trials=("$dir"/*.csv.gz "$dir"/*.csv)
((${#trials[@]})) || { echo "eval_broad: no trial files (*.csv.gz, *.csv) in $dir" >&2; exit 2; }
cargo build --release --quiet --bin trifuse
bin=target/release/trifuse
summary=()
for filter in kalman complementary; do
  for mode in 9D 6D; do
    flag=(); [ "$mode" = 6D ] && flag=(--6d)
    echo "### $filter, $mode (${#trials[@]} trials from $dir)"
    out=$("$bin" eval --filter "$filter" "${flag[@]}" "${trials[@]}" 2>/dev/null)
    echo "$out"; echo
    mean=$(printf '%s\n' "$out" | sed -n 's/^| \*\*mean\*\* | \*\*\([0-9.NA]*\)\*\*.*/\1/p')
    summary+=("| $filter | $mode | $mean |")
  done
done
echo "### Summary (mean total RMSE, deg)"
echo "| filter | mode | mean |"
echo "|---|---|---|"
printf '%s\n' "${summary[@]}"
