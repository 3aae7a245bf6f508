#!/usr/bin/env python3
"""The longest functions of a Rust source tree (lines from `fn` to its closing brace,
tests excluded): `scripts/fn_lengths.py [SRC_DIR] [N]`. Issue 13 quotes it before and
after splitting the long functions."""
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "src"
top = int(sys.argv[2]) if len(sys.argv) > 2 else 15
fn_re = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?(?:const\s+)?fn\s+(\w+)")


def code_braces(line):
    line = re.sub(r'"(?:[^"\\]|\\.)*"', '""', line)
    line = re.sub(r"'(?:[^'\\]|\\.)'", "''", line)
    line = line.split("//")[0]
    return line.count("{") - line.count("}")


rows = []
for d, _, files in os.walk(root):
    for f in files:
        if not f.endswith(".rs"):
            continue
        path = os.path.join(d, f)
        lines = open(path, encoding="utf-8").read().split("\n")
        # Unit tests are not the code's functions.
        for i, l in enumerate(lines):
            if l.startswith("#[cfg(test)]"):
                lines = lines[:i]
                break
        i = 0
        while i < len(lines):
            m = fn_re.match(lines[i])
            if not m:
                i += 1
                continue
            depth, j, started = 0, i, False
            while j < len(lines):
                b = code_braces(lines[j])
                if "{" in lines[j].split("//")[0]:
                    started = True
                depth += b
                if started and depth <= 0:
                    break
                if not started and lines[j].rstrip().endswith(";"):
                    break  # a declaration without a body
                j += 1
            if started:
                rows.append((j - i + 1, os.path.relpath(path, root), m.group(1)))
            i += 1
rows.sort(reverse=True)
for n, p, name in rows[:top]:
    print(f"{n:5d}  {p}  {name}")
