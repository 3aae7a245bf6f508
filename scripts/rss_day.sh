#!/usr/bin/env bash
# A day of recording, time-compressed (issue 26.4): `trifuse demo --speed 0` records 24 h
# of the virtual board at 819.2 frames/s (70.8 M frames) into a bag split every
# MAX_BAG_SIZE bytes, while this script samples the process's RSS (/proc/PID/status)
# every 0.2 s of wall time. Wall time maps to data time linearly (the demo runs at a
# steady pace). For comparison the same for 2 h without splitting. Prints a markdown
# section and writes the curve as an SVG (default docs/rss_day.svg).
# About 12 minutes on 2 cores and 16 GB of temporary disk (deleted at the end).
# usage: scripts/rss_day.sh [HOURS (24)] [SVG]
set -euo pipefail
cd "$(dirname "$0")/.."
hours=${1:-24}
svg=${2:-docs/rss_day.svg}
max_bag_size=${MAX_BAG_SIZE:-67108864}
exec 3>&1 1>&2
cargo build --release --quiet --features zenoh,security
bin=$PWD/target/release/trifuse
work=$(mktemp -d "${TMPDIR:-/var/tmp}/trifuse-day.XXXXXX")
trap 'rm -rf "$work"' EXIT

record() { # label, seconds of data, extra demo args...
  local label=$1 secs=$2; shift 2
  "$bin" demo --no-publish --speed 0 --duration "$secs" --scenario seed_tilt --seed 5 \
    --record "$work/$label" "$@" >"$work/$label.log" 2>&1 &
  local pid=$! t0
  t0=$(date +%s.%N)
  : >"$work/$label.rss"
  while kill -0 "$pid" 2>/dev/null; do
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
    [ -n "$rss" ] && echo "$(date +%s.%N) $rss" >>"$work/$label.rss"
    sleep 0.2
  done
  wait "$pid" || { cat "$work/$label.log"; exit 1; }
  echo "$t0 $(date +%s.%N) $secs $(du -sb "$work/$label" | cut -f1) $(ls "$work/$label" | grep -c '\.mcap$')" >"$work/$label.span"
  rm -rf "${work:?}/$label"
}
echo "rss_day: $hours h split every $max_bag_size bytes"
record split $((hours * 3600)) --ros-args -p max_bag_size:=$max_bag_size
echo "rss_day: 2 h without splitting"
record whole 7200

python3 - "$work" "$svg" "$hours" "$max_bag_size" <<'PY' >&3
import sys
work, svg, hours, max_bag = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])

def load(label):
    t0, t1, secs, size, files = open(f"{work}/{label}.span").read().split()
    t0, t1, secs = float(t0), float(t1), float(secs)
    pts = []
    for line in open(f"{work}/{label}.rss"):
        t, kib = line.split()
        # Data time: the demo's pace is steady, so wall time maps linearly.
        pts.append(((float(t) - t0) / (t1 - t0) * secs, int(kib) / 1024))
    return pts, secs, int(size), int(files), t1 - t0

def after_first_minute(pts):
    ref = next((r for s, r in pts if s >= 60), pts[0][1])
    rest = [r for s, r in pts if s >= 60]
    return ref, min(rest), max(rest)

split, secs, size, files, wall = load("split")
ref, lo, hi = after_first_minute(split)
whole, wsecs, wsize, _, wwall = load("whole")
wref, _, whi = after_first_minute(whole)
slope = (whole[-1][1] - wref) / ((whole[-1][0] - 60) / 3600)
print(f"\n## A day of recording (`scripts/rss_day.sh`)\n")
print(f"`trifuse demo --speed 0` records {secs / 3600:.0f} h of the virtual board at 819.2 frames/s")
print(f"({secs * 819.2 / 1e6:.1f} M frames) in {wall:.0f} s of wall time, into a bag split every")
print(f"{max_bag / 2**20:.0f} MiB (`max_bag_size`); RSS sampled every 0.2 s, plotted in")
print(f"`{svg}` against data time.\n")
print("| recording | bag | RSS after 1 min of data | min / max after it | max - min |")
print("|---|---|---|---|---|")
print(f"| {secs / 3600:.0f} h, split every {max_bag / 2**20:.0f} MiB | {size / 1e9:.1f} GB in {files} files | {ref:.1f} MiB | {lo:.1f} / {hi:.1f} MiB | {hi - lo:.1f} MiB |")
print(f"| 2 h, one file | {wsize / 1e9:.2f} GB | {wref:.1f} MiB | - / {whi:.1f} MiB | grows {slope:.1f} MiB per hour |")
ok = max(abs(hi - ref), abs(ref - lo)) <= 2.0
print(f"\nTarget: within 2 MiB of the value after the first minute: "
      f"{'met' if ok else 'MISSED'} ({max(abs(hi - ref), abs(ref - lo)):.2f} MiB).")
print("Without splitting, the writer keeps each chunk's index (77 bytes plus 10 per channel")
print("in it, `bag/mcap_out.rs`) until the file's summary is written, so a single file's RSS")
print("may grow with its length (the mcap crate's writer kept about 550 bytes per chunk); a")
print("split bag frees them at each file's end. A split bag hands its compressor thread from")
print("one file to the next (session 19: one thread per file had swung the RSS by 1.9 MiB).")

# The SVG: RSS (MiB) against data time (h), both recordings.
W, H, L, B = 720, 360, 60, 40
xmax = max(secs, wsecs) / 3600
ymax = max(hi, whi) * 1.15
def path(pts, colour):
    d = " ".join(f"{'M' if i == 0 else 'L'}{L + s / 3600 / xmax * (W - L - 20):.1f},{H - B - r / ymax * (H - B - 20):.1f}"
                 for i, (s, r) in enumerate(pts[:: max(1, len(pts) // 2000)]))
    return f'<path d="{d}" fill="none" stroke="{colour}" stroke-width="1.5"/>'
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<line x1="{L}" y1="{H - B}" x2="{W - 20}" y2="{H - B}" stroke="black"/>',
       f'<line x1="{L}" y1="20" x2="{L}" y2="{H - B}" stroke="black"/>']
for k in range(0, int(xmax) + 1, max(1, int(xmax) // 8)):
    x = L + k / xmax * (W - L - 20)
    out.append(f'<text x="{x:.0f}" y="{H - B + 16}" text-anchor="middle">{k}</text>')
for k in range(0, int(ymax) + 1, max(1, int(ymax) // 6)):
    y = H - B - k / ymax * (H - B - 20)
    out.append(f'<text x="{L - 6}" y="{y + 4:.0f}" text-anchor="end">{k}</text>')
out.append(f'<text x="{(W + L) / 2:.0f}" y="{H - 6}" text-anchor="middle">data time (h), 819.2 frames/s</text>')
out.append(f'<text x="14" y="{H / 2:.0f}" transform="rotate(-90 14 {H / 2:.0f})" text-anchor="middle">RSS (MiB)</text>')
out.append(path(split, "#1f77b4"))
out.append(path(whole, "#d62728"))
out.append(f'<text x="{L + 10}" y="34" fill="#1f77b4">split every {max_bag / 2**20:.0f} MiB ({secs / 3600:.0f} h)</text>')
out.append(f'<text x="{L + 10}" y="50" fill="#d62728">one file (2 h)</text>')
out.append("</svg>")
open(svg, "w").write("\n".join(out) + "\n")
PY
