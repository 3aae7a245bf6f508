#!/usr/bin/env python3
"""Cuts the BROAD excerpts that the tests carry (tests/data/broad/) from full trials.

Usage: scripts/make_broad_excerpts.py [SRC_DIR]   (default ../shared/data/broad)

Each excerpt is the trial's first EXCERPT_S seconds, unchanged otherwise (same header,
same rows, same precision), gzipped without a timestamp so a rerun is byte-identical.
100 s keeps the initial rest phase and 55-70 s of the motion phase; each file stays
under 1.5 MiB (the repository's limit is 2 MiB a file, 8 MiB in all).
"""
import gzip
import io
import os
import sys

EXCERPT_S = 100.0
TRIALS = [
    "01_undisturbed_slow_rotation_A",
    "08_undisturbed_fast_rotation_with_breaks_A",
    "10_undisturbed_slow_translation_A",
    "15_undisturbed_fast_translation_A",
    "33_disturbed_attached_magnet_2cm",
]

def main() -> None:
    here = os.path.dirname(os.path.abspath(__file__))
    src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "shared", "data", "broad")
    dst = os.path.join(here, "..", "tests", "data", "broad")
    os.makedirs(dst, exist_ok=True)
    for name in TRIALS:
        with gzip.open(os.path.join(src, name + ".csv.gz"), "rt") as f:
            lines = f.read().splitlines()
        kept = lines[:2] + [l for l in lines[2:] if float(l.split(",", 1)[0]) < EXCERPT_S]
        buf = io.BytesIO()
        with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=9) as g:
            g.write(("\n".join(kept) + "\n").encode())
        out = os.path.join(dst, name + ".csv.gz")
        with open(out, "wb") as f:
            f.write(buf.getvalue())
        print(f"{out}: {len(kept) - 2} rows, {len(buf.getvalue())} bytes")

if __name__ == "__main__":
    main()
