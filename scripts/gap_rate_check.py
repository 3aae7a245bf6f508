#!/usr/bin/env python3
"""How well two rate models predict the rotation a gap hides (issue 27; docs/fusion.md,
"Session 20"). A kinematic check on real gyro data, no filter involved.

usage: gap_rate_check.py [--slow] NAME=DIR [NAME=DIR ...]
  DIR holds trial files (*.csv.gz, the BROAD format). Every 0.37 s of a trial's moving
  phase after 5 s, a gap of 0.1, 0.3 and 1 s is cut; the hidden rotation (the trapezoid
  integral of the gyro over it, per body axis) is compared with:
  - the line between the rates at both ends (`core/fusion/driver.rs`, the bridge), with
    its sigma (`gap_sigma_rad`: the norm of the rate change over sqrt(12), plus 2 deg/s,
    times T, on each of the three axes);
  - a first-order Gauss-Markov rate fitted to the 2 s before the gap (mean and variance
    over 2 s, the correlation time from the share that passes a 0.1 s high-pass,
    tau = L (s^2 / hp - 1)), with the conditional mean given both ends,
    mu T + (x0 + x1) tau tanh(T / 2 tau), and the conditional variance
    2 s^2 tau^2 (u - 2 tanh(u / 2)), u = T / tau, plus the mean's own error, per axis
    (at least the line's dw_i^2 T^2 / 12), plus 2 deg/s times T.
  --slow keeps only the gaps whose ends both turn at 5 to 30 deg/s (the gap test's case).
Prints, per dataset and gap length: the rms and 90th percentile of each model's error
(deg, the norm over the axes), and the rms of |error| over the predicted total standard
deviation ("z": 1 when the uncertainty is right, above 1 when it is understated).
"""
import glob
import gzip
import os
import sys

import numpy as np
from scipy.signal import lfilter

TM, L = 2.0, 0.1
S2 = np.radians(2.0) ** 2


def ema(x, k):
    return lfilter([k], [1, -(1 - k)], x, axis=0)


def load(f):
    return np.loadtxt(gzip.open(f, "rt"), delimiter=",", skiprows=2, usecols=(0, 1, 2, 3, 14))


def main():
    slow = "--slow" in sys.argv
    for arg in [a for a in sys.argv[1:] if not a.startswith("--")]:
        name, d = arg.split("=", 1)
        acc = {T: {"line": [], "gm": [], "zl": [], "zg": []} for T in (0.1, 0.3, 1.0)}
        for f in sorted(glob.glob(os.path.join(d, "*.csv.gz"))):
            a = load(f)
            t, w, mov = a[:, 0], a[:, 1:4], a[:, 4] > 0
            dt = np.median(np.diff(t))
            k, kp = dt / TM, min(dt / L, 1.0)
            mu = ema(w, k)
            var = ema((w - mu) ** 2, k)
            hp = ema((w - ema(w, kp)) ** 2, k)
            tau = np.clip(L * (var / np.maximum(hp, 1e-30) - 1), 0, 1e3)
            cw = np.vstack([np.zeros(3), np.cumsum(0.5 * (w[1:] + w[:-1]) * dt, axis=0)])
            for T in acc:
                n = int(round(T / dt))
                idx = np.arange(int(5 / dt), len(t) - n - 1, max(1, int(0.37 / dt)))
                idx = idx[mov[idx] & mov[idx + n]]
                if slow:
                    r0 = np.degrees(np.linalg.norm(w[idx], axis=1))
                    r1 = np.degrees(np.linalg.norm(w[idx + n], axis=1))
                    idx = idx[(r0 > 5) & (r0 < 30) & (r1 > 5) & (r1 < 30)]
                if len(idx) == 0:
                    continue
                w0, w1, truth = w[idx], w[idx + n], cw[idx + n] - cw[idx]
                line = (w0 + w1) * T / 2
                m, s2, ta = mu[idx], var[idx], tau[idx]
                u = T / np.maximum(ta, 1e-12)
                th = np.where(u < 1e-6, 0.5 * T, ta * np.tanh(u / 2))
                gm = m * T + (w0 - m + w1 - m) * th
                iv = 2 * s2 * ta**2 * (u - 2 * np.tanh(u / 2))
                iv = np.where(u < 1e-3, s2 * T**3 / (6 * np.maximum(ta, 1e-12)), iv)
                mv = s2 * ta / (ta + TM) * (T - 2 * th) ** 2
                lv = (w1 - w0) ** 2 * T * T / 12
                # Total variance of the 3-axis error. The driver adds its sigma^2 to each
                # of the three axes; the model's variance is per axis, plus 2 deg/s each.
                vg = np.maximum(iv + mv, lv).sum(1) + 3 * S2 * T * T
                dw2 = ((w1 - w0) ** 2).sum(1)
                vl = 3 * (dw2 / 12 + S2) * T * T
                el = np.linalg.norm(line - truth, axis=1)
                eg = np.linalg.norm(gm - truth, axis=1)
                acc[T]["line"] += list(el)
                acc[T]["gm"] += list(eg)
                acc[T]["zl"] += list(el**2 / vl)
                acc[T]["zg"] += list(eg**2 / vg)
        for T, r in acc.items():
            if not r["line"]:
                continue
            el, eg = np.array(r["line"]), np.array(r["gm"])
            rms = lambda e: np.degrees(np.sqrt((e**2).mean()))
            p90 = lambda e: np.degrees(np.percentile(e, 90))
            print(f"| {name} | {T:.1f} | {len(el)} | {rms(el):.2f} / {p90(el):.2f} | {rms(eg):.2f} / {p90(eg):.2f} | "
                  f"{np.sqrt(np.mean(r['zl'])):.2f} | {np.sqrt(np.mean(r['zg'])):.2f} |")


if __name__ == "__main__":
    main()
