#!/usr/bin/env bash
# Robustness variants (scripts/make_variants.py) of every trial in DIR, scored by trifuse
# eval (every filter the node offers) and by VQF (Python vqf, defaults) in the same run:
# the table docs/fusion.md quotes.
# Usage: scripts/eval_variants.sh [DIR] [VARIANT ...]   (DIR default ../shared/data/broad)
# Needs the interop venv (.venv, made by scripts/test.sh; vqf and numpy are in it).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-../shared/data/broad}
shift || true
variants=("$@")
((${#variants[@]})) || variants=(clean bias+3 bias-3 ramp rate25 rate100 rate1000 noise2 jitter sat300 accscale)
py=${TRIFUSE_PYTHON:-.venv/bin/python}
# TRIFUSE_BIN: score a given build (e.g. a copy, while target/ is rebuilt).
bin=${TRIFUSE_BIN:-}
[ -n "$bin" ] || { cargo build --release --quiet --bin trifuse; bin=target/release/trifuse; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
mean() { "$py" -c 'import json,sys; m=json.load(sys.stdin)["mean_total_deg"]; print("-" if m is None else f"{m:.2f}")'; }
echo "| variant | Kalman 9D | VQF 9D | Kalman 6D | VQF 6D | complementary 9D | complementary 6D |"
echo "|---|---|---|---|---|---|---|"
for v in "${variants[@]}"; do
  if [ "$v" = clean ]; then files=("$dir"/*.csv.gz)
  else
    rm -rf "$tmp/$v"; python3 scripts/make_variants.py "$tmp/$v" "$v" "$dir"/*.csv.gz >/dev/null
    files=("$tmp/$v"/*.csv.gz)
  fi
  row="| $v"
  for six in "" --6d; do
    k=$("$bin" eval --filter kalman --json $six "${files[@]}" 2>/dev/null | mean)
    q=$("$py" scripts/vqf_eval.py $six "${files[@]}" 2>/dev/null | mean)
    row+=" | $k | $q"
  done
  for six in "" --6d; do
    c=$("$bin" eval --filter complementary --json $six "${files[@]}" 2>/dev/null | mean)
    row+=" | $c"
  done
  echo "$row |"
  [ "$v" = clean ] || rm -rf "$tmp/$v"
done
