#!/usr/bin/env python3
"""Robustness variants of trial files in the BROAD format (issue: fusion that holds on data it
was never tuned on). Each variant is a new trial file; `trifuse eval` scores it as usual.

usage: scripts/make_variants.py OUT_DIR VARIANT TRIAL.csv.gz [TRIAL ...]
VARIANT (seeded, so a rerun writes the same files):
  bias+3 / bias-3   constant gyro bias of +3 / -3 deg/s on every axis
  ramp              gyro bias ramp of 0.05 deg/s per minute on every axis
  rate25|rate50|rate100|rate1000
                    resampled to that rate: down by delta angle (the rotation over each
                    output period, from the fine samples) and the newest acc/mag; up by
                    linear interpolation of rate, force and field (1000 Hz)
  noise2            gyro, accelerometer and magnetometer noise doubled (white noise of the
                    trial's own rest-phase standard deviation added)
  jitter            timestamps jittered by up to +-30 % of the sample period (uniform),
                    the samples unchanged (a host that stamps on receipt)
  sat300            gyro clipped at +-300 deg/s per axis
  accscale          accelerometer scale errors of +1 %, -1 %, +1 % on x, y, z
Ground truth and the moving flag are kept (interpolated to the new stamps for rates).
"""
import gzip
import math
import os
import random
import sys

D2R = math.pi / 180.0


def read(path):
    op = gzip.open if path.endswith(".gz") else open
    with op(path, "rt") as f:
        lines = f.read().splitlines()
    rate = float(lines[0].split("sampling_rate_hz=")[1])
    rows = [l.split(",") for l in lines[2:] if l.strip()]
    return lines[0], lines[1], rate, rows


def fmt(x):
    return f"{x:.6f}"


def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def exp_q(v):
    n = math.sqrt(sum(x * x for x in v))
    if n < 1e-15:
        return (1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2])
    s = math.sin(n / 2) / n
    return (math.cos(n / 2), s * v[0], s * v[1], s * v[2])


def log_q(q):
    w, x, y, z = q
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-15:
        return (2 * x, 2 * y, 2 * z)
    a = 2 * math.atan2(n, w) / n
    return (a * x, a * y, a * z)


def resample(rate, rows, new_rate):
    """Rows at new_rate. Down: delta-angle gyro over each output period; up: linear."""
    t0 = float(rows[0][0])
    fine_dt = 1.0 / rate
    out = []
    if new_rate < rate:
        k = 0
        q = (1.0, 0.0, 0.0, 0.0)
        acc_t = 0.0
        period = 1.0 / new_rate
        next_t = t0 + period
        for r in rows:
            g = [float(x) for x in r[1:4]]
            q = quat_mul(q, exp_q([x * fine_dt for x in g]))
            acc_t = float(r[0])
            if acc_t + 1e-9 >= next_t:
                rv = log_q(q)
                r2 = list(r)
                r2[0] = fmt(next_t - t0)
                r2[1:4] = [fmt(x / period) for x in rv]
                out.append(r2)
                q = (1.0, 0.0, 0.0, 0.0)
                next_t += period
        return out
    # Up: linear interpolation between neighbours (truth: nearest, it is an orientation).
    t_end = float(rows[-1][0])
    n_out = int((t_end - t0) * new_rate)
    j = 0
    for i in range(n_out):
        t = t0 + i / new_rate
        while j + 1 < len(rows) - 1 and float(rows[j + 1][0]) <= t:
            j += 1
        a, b = rows[j], rows[j + 1]
        ta, tb = float(a[0]), float(b[0])
        u = 0.0 if tb <= ta else min(max((t - ta) / (tb - ta), 0.0), 1.0)
        r2 = list(a if u < 0.5 else b)
        r2[0] = fmt(t - t0)
        for c in range(1, 10):
            r2[c] = fmt(float(a[c]) * (1 - u) + float(b[c]) * u)
        out.append(r2)
    return out


def rest_std(rows, cols):
    """Per-column standard deviation over the first 5 s (the trials start at rest)."""
    t0 = float(rows[0][0])
    seg = [r for r in rows if float(r[0]) - t0 < 5.0]
    res = []
    for c in cols:
        v = [float(r[c]) for r in seg]
        m = sum(v) / len(v)
        res.append(math.sqrt(sum((x - m) ** 2 for x in v) / len(v)))
    return res


def variant(name, rate, rows, rng):
    if name in ("bias+3", "bias-3"):
        b = (3.0 if name == "bias+3" else -3.0) * D2R
        for r in rows:
            for c in (1, 2, 3):
                r[c] = fmt(float(r[c]) + b)
        return rate, rows
    if name == "ramp":
        t0 = float(rows[0][0])
        for r in rows:
            b = 0.05 * D2R * (float(r[0]) - t0) / 60.0
            for c in (1, 2, 3):
                r[c] = fmt(float(r[c]) + b)
        return rate, rows
    if name.startswith("rate"):
        new = float(name[4:])
        return new, resample(rate, rows, new)
    if name == "noise2":
        cols = list(range(1, 10))
        sd = rest_std(rows, cols)
        for r in rows:
            for c, s in zip(cols, sd):
                r[c] = fmt(float(r[c]) + rng.gauss(0.0, s))
        return rate, rows
    if name == "jitter":
        dt = 1.0 / rate
        for r in rows:
            r[0] = f"{float(r[0]) + rng.uniform(-0.3, 0.3) * dt:.6f}"
        return rate, rows
    if name == "sat300":
        m = 300.0 * D2R
        for r in rows:
            for c in (1, 2, 3):
                r[c] = fmt(max(-m, min(m, float(r[c]))))
        return rate, rows
    if name == "accscale":
        for r in rows:
            for c, s in zip((4, 5, 6), (1.01, 0.99, 1.01)):
                r[c] = fmt(float(r[c]) * s)
        return rate, rows
    sys.exit(f"make_variants: unknown variant {name!r}")


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    out_dir, name, trials = sys.argv[1], sys.argv[2], sys.argv[3:]
    os.makedirs(out_dir, exist_ok=True)
    for path in trials:
        head, cols, rate, rows = read(path)
        rng = random.Random(f"{name}:{os.path.basename(path)}")
        new_rate, rows = variant(name, rate, rows, rng)
        trial = head.split("BROAD trial ", 1)[1].split(",")[0]
        base = f"{trial}_{name}"
        with gzip.open(os.path.join(out_dir, base + ".csv.gz"), "wt", compresslevel=1) as f:
            f.write(f"# BROAD trial {base}, sampling_rate_hz={new_rate:.6f}\n{cols}\n")
            for r in rows:
                f.write(",".join(r) + "\n")
        print(f"{base}: {len(rows)} rows at {new_rate:g} Hz")


if __name__ == "__main__":
    main()
