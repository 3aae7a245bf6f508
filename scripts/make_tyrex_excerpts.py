#!/usr/bin/env python3
"""Cuts the Tyrex excerpts the tests carry (tests/data/tyrex/) from converted trials.

Usage: scripts/make_tyrex_excerpts.py CONVERTED_DIR
  CONVERTED_DIR: the output of scripts/convert_tyrex.py (<phone>/<trial>.csv.gz).

Each excerpt is the trial's first EXCERPT_S seconds, unchanged otherwise, gzipped
without a timestamp so a rerun is byte-identical. One trial per phone (three IMUs, three
rates): a walk with the phone held (Nexus 5, 200 Hz), an arm swinging the phone
(iPhone 4S, 107 Hz: the shaking test on the force vector, docs/fusion.md "6D"), and
augmented-reality use (iPhone 5, 94 Hz); and a phone in a running hand (iPhone 4S: 2 g
and up to 400 deg/s from the first sample, the recovery of a force rejected for its norm,
docs/fusion.md "Session 10").
"""
import gzip
import io
import os
import sys

EXCERPT_S = 60.0
TRIALS = [
    "Nexus5/Thibaud_Nexus5_NoDist_Texting",
    "iPhone4S/Thibaud_iPhone4S_NoDist_Swinging",
    "iPhone5/Guillaume_iPhone5_NoDist_AR",
    "iPhone4S/Jakob_iPhone4S_NoDist_RunningHand",
]


def main() -> None:
    if len(sys.argv) != 2:
        sys.exit(__doc__.split("\n\n")[1])
    here = os.path.dirname(os.path.abspath(__file__))
    dst = os.path.join(here, "..", "tests", "data", "tyrex")
    os.makedirs(dst, exist_ok=True)
    for name in TRIALS:
        with gzip.open(os.path.join(sys.argv[1], name + ".csv.gz"), "rt") as f:
            lines = f.read().splitlines()
        kept = lines[:2] + [l for l in lines[2:] if float(l.split(",", 1)[0]) < EXCERPT_S]
        buf = io.BytesIO()
        with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=9) as g:
            g.write(("\n".join(kept) + "\n").encode())
        out = os.path.join(dst, os.path.basename(name) + ".csv.gz")
        with open(out, "wb") as f:
            f.write(buf.getvalue())
        print(f"{out}: {len(kept) - 2} rows, {len(buf.getvalue())} bytes")


if __name__ == "__main__":
    main()
