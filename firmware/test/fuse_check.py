#!/usr/bin/env python3
"""Compares the fuse bytes in each firmware ELF (.fuse section: low, high[, extended],
written by avr-libc's FUSES in src/main.c) with the fuse table in README.md, so the
documentation and what `make fuses` programs cannot drift apart.

usage: fuse_check.py README.md build/trifuse-atmega8.elf build/trifuse-atmega328p.elf
"""
import os
import re
import subprocess
import sys
import tempfile

NAMES = ["lfuse", "hfuse", "efuse"]  # order of the bytes in .fuse


def readme_table(path):
    """{mcu: {fuse: value}} from rows like '| ATmega8 | lfuse | `0x3F` | ...'."""
    table = {}
    row = re.compile(r"^\|\s*(ATmega\w+)\s*\|\s*(lfuse|hfuse|efuse)\s*\|\s*`?0x([0-9A-Fa-f]{2})`?\s*\|")
    with open(path) as f:
        for line in f:
            m = row.match(line)
            if m:
                table.setdefault(m.group(1).lower(), {})[m.group(2)] = int(m.group(3), 16)
    return table


def elf_fuses(elf):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "fuse.bin")
        subprocess.run(["avr-objcopy", "-j", ".fuse", "-O", "binary", elf, out], check=True)
        with open(out, "rb") as f:
            data = f.read()
    return dict(zip(NAMES, data))


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    table = readme_table(sys.argv[1])
    failed = False
    for elf in sys.argv[2:]:
        mcu = re.search(r"trifuse-(\w+)\.elf$", elf).group(1)
        got = elf_fuses(elf)
        want = table.get(mcu)
        if not got:
            print(f"fuse-check {mcu}: FAIL no .fuse section in {elf}")
            failed = True
            continue
        if not want:
            print(f"fuse-check {mcu}: FAIL no fuse rows for {mcu} in {sys.argv[1]}")
            failed = True
            continue
        text = " ".join(f"{k} 0x{v:02X}" for k, v in got.items())
        if got == want:
            print(f"fuse-check {mcu}: {text} (ELF .fuse) = README.md")
        else:
            doc = " ".join(f"{k} 0x{v:02X}" for k, v in want.items())
            print(f"fuse-check {mcu}: FAIL ELF .fuse has {text}, README.md says {doc}")
            failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
