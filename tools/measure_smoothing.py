"""Measure the smoother's band coverage and the gradient judgement's error rates.

Usage: python tools/measure_smoothing.py [--replicates 200]

Prints the tables quoted in docs/measured-curves.md: pointwise coverage of the 90 % bands
of mu and dmu/dv over seeded replicates (a known smooth curve plus normal scatter), and how
often the gradient assessment calls a lining "negative beyond noise" (at the limit: the false
alarm rate; issue 11's good and falling linings), for the default span and for the
cross-validated one. Deterministic: replicate k uses seed k.
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from clutch_judder.materials.gradient import NEGATIVE_BEYOND_NOISE, gradient_assessment
from clutch_judder.materials.smoothing import DEFAULT_SPAN, SPAN_CV, smooth_curve

SIGMA_MU = 0.002
RIG_SPEEDS_M_S = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0,
                           6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0])
DESIGNS = {
    "21 rig speeds (dense below 2 m/s)": RIG_SPEEDS_M_S,
    "41 uniform speeds 0-20 m/s": np.linspace(0.0, 20.0, 41),
    "up/down sweep, 21 speeds x 2": np.concatenate([np.linspace(0, 20, 21),
                                                    np.linspace(20, 0, 21)]),
}
CURVES = {  # name: (mu(v) [-], dmu/dv(v) [s/m])
    "gentle 0.38 + 0.03 (1 - exp(-v/8))": (lambda v: 0.38 + 0.03 * (1 - np.exp(-v / 8.0)),
                                           lambda v: 0.03 / 8.0 * np.exp(-v / 8.0)),
    "steep 0.38 + 0.04 (1 - exp(-v/3))": (lambda v: 0.38 + 0.04 * (1 - np.exp(-v / 3.0)),
                                          lambda v: 0.04 / 3.0 * np.exp(-v / 3.0)),
}


def coverage(speed, truth, bandwidth, replicates: int) -> tuple[float, float]:
    """Mean over the grid of the fraction of replicates whose 90 % bands hold mu, dmu/dv."""
    mu_of, slope_of = truth
    hits_mu, hits_slope = [], []
    for seed in range(replicates):
        noisy = mu_of(speed) + np.random.default_rng(seed).normal(0, SIGMA_MU, speed.size)
        curve = smooth_curve(speed, noisy, bandwidth=bandwidth)
        band, grid = curve.pointwise_band(0.9), np.array(curve.speed_m_s)
        hits_mu.append(np.mean((band["mu_lo"] <= mu_of(grid)) & (mu_of(grid) <= band["mu_hi"])))
        hits_slope.append(np.mean((band["slope_lo"] <= slope_of(grid))
                                  & (slope_of(grid) <= band["slope_hi"])))
    return float(np.mean(hits_mu)), float(np.mean(hits_slope))


def classifications(mu0, slope, pair, bandwidth, limit, replicates) -> Counter:
    """Counts of each classification over replicates of a straight lining on the rig speeds."""
    counts = Counter()
    for seed in range(replicates):
        mu = mu0 + slope * RIG_SPEEDS_M_S + np.random.default_rng(seed).normal(
            0, SIGMA_MU, RIG_SPEEDS_M_S.size)
        if pair:
            mu[1] += 2 * SIGMA_MU
            mu[2] -= 2 * SIGMA_MU
        curve = smooth_curve(RIG_SPEEDS_M_S, mu, bandwidth=bandwidth)
        counts[gradient_assessment(curve, 0.0, 17.0, limit).classification] += 1
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicates", type=int, default=200)
    n = parser.parse_args().replicates
    spans = {f"span {DEFAULT_SPAN} (default)": DEFAULT_SPAN, "loo-cv": SPAN_CV}
    print("| curve | design | span | mu coverage | slope coverage |\n|---|---|---|---|---|")
    for cname, truth in CURVES.items():
        for dname, speed in DESIGNS.items():
            for sname, bandwidth in spans.items():
                mu_cov, slope_cov = coverage(speed, truth, bandwidth, n)
                print(f"| {cname} | {dname} | {sname} | {mu_cov:.3f} | {slope_cov:.3f} |")
    print("\n| lining (21 rig speeds, sigma 0.002) | limit s/m | span | negative beyond noise "
          "| within noise | holds |\n|---|---|---|---|---|---|")
    cases = {"flat, at the limit": (0.40, 0.0, False, 0.0),
             "flat + noisy pair": (0.40, 0.0, True, 0.0),
             "good +0.0025 + noisy pair": (0.40, 0.0025, True, 0.0),
             "falling -0.004 + noisy pair": (0.47, -0.004, True, -0.0015)}
    for name, (mu0, slope, pair, limit) in cases.items():
        for sname, bandwidth in spans.items():
            c = classifications(mu0, slope, pair, bandwidth, limit, n)
            print(f"| {name} | {limit:g} | {sname} | {c[NEGATIVE_BEYOND_NOISE] / n:.3f} | "
                  f"{c['within noise'] / n:.3f} | {c['holds'] / n:.3f} |")


if __name__ == "__main__":
    main()
