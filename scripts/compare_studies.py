#!/usr/bin/env python3
"""Paired comparison of two `atc study` directories run with the same seeds.

    scripts/compare_studies.py BASELINE/study.json VARIANT/study.json

Replicate k of both studies uses the same seed (derived from the config's seed
and k), so the operator's hand, the camera noise and the digitizer draws are
common to both: the per-replicate difference of a cell's mean delta_rms is
paired. Prints a Markdown table per geometry and mode: the variant's mean with
its 95 % Student-t interval over the replicates, the baseline's, and the mean
paired difference (variant - baseline) with its 95 % t interval.
"""
import json
import math
import statistics
import sys

# Two-sided 95 % Student t quantiles, df 1..10.
T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228]


def interval(values):
    n = len(values)
    m = statistics.fmean(values)
    if n < 2:
        return m, float("nan"), float("nan")
    half = T95[min(n - 1, len(T95)) - 1] * statistics.stdev(values) / math.sqrt(n)
    return m, m - half, m + half


def main(base_path, variant_path):
    base = json.load(open(base_path))
    var = json.load(open(variant_path))
    if base["replicate_seeds"] != var["replicate_seeds"]:
        sys.exit("the studies were run with different seeds: no pairing")
    cells = {(c["geometry"], c["mode"]): c for c in base["cells"]}
    print("| geometry | mode | variant [mm] (95 % CI) | baseline [mm] (95 % CI) "
          "| paired difference [mm] (95 % CI) |")
    print("|---|---|---|---|---|")
    for c in var["cells"]:
        b = cells[(c["geometry"], c["mode"])]
        v_m, v_lo, v_hi = interval(c["replicate_means_mm"])
        b_m, b_lo, b_hi = interval(b["replicate_means_mm"])
        diffs = [x - y for x, y in zip(c["replicate_means_mm"], b["replicate_means_mm"])]
        d_m, d_lo, d_hi = interval(diffs)
        print(f"| {c['geometry']} | {c['mode']} | {v_m:.3f} [{v_lo:.3f}, {v_hi:.3f}] "
              f"| {b_m:.3f} [{b_lo:.3f}, {b_hi:.3f}] "
              f"| {d_m:+.3f} [{d_lo:+.3f}, {d_hi:+.3f}] |")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
