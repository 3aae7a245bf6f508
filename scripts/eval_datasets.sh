#!/usr/bin/env bash
# The evaluation across datasets that docs/fusion.md quotes (issue 27): every filter,
# VQF and Offline VQF in the same run, the scale estimate per trial, leave one dataset
# out, gaps. Datasets: BROAD (../shared/data/broad or $BROAD_DIR) and whatever the
# converters wrote under DATA (default data/, see docs/datasets.md):
#   scripts/convert_tyrex.py SRC data/tyrex        (SRC: a clone of tyrex-team/benchmarks-attitude-smartphones)
#   scripts/convert_rasteiro.py SRC data/rasteiro  (SRC: a clone of miguelrasteiro/IMU_dataset)
# Usage: scripts/eval_datasets.sh [DATA] [--no-gaps | --gaps-only]   (about 15 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
# DATA is optional: an option in its place is an option (`--no-gaps` alone once read
# as a folder and evaluated BROAD only).
data=data
if [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; then data=$1; shift; fi
py=${TRIFUSE_PYTHON:-.venv/bin/python}
if ! "$py" -c 'import numpy, scipy, vqf' 2>/dev/null; then
  [ -x "$py" ] || python3 -m venv .venv
  py=.venv/bin/python
  "$py" -m pip install -q --disable-pip-version-check -r scripts/requirements-datasets.txt
fi
[ -n "${TRIFUSE_BIN:-}" ] || cargo build --release --quiet --bin trifuse
sets=()
broad=${BROAD_DIR:-../shared/data/broad}
[ -d "$broad" ] && sets+=("broad=$broad")
for d in "$data"/*/*/; do
  ls "$d"*.csv.gz >/dev/null 2>&1 || continue
  d=${d%/}
  sets+=("$(basename "$(dirname "$d")")/$(basename "$d")=$d")
done
((${#sets[@]})) || { echo "eval_datasets: no dataset (BROAD at $broad, converted trials under $data/<set>/<device>/)" >&2; exit 2; }
exec "$py" scripts/eval_datasets.py "$@" "${sets[@]}"
