#!/usr/bin/env python3
"""Ablation table from `atc study` outputs (docs/experiment.md, "Ablations").

Usage:
  scripts/ablation_table.py --baseline BASE/study.json ABL1/study.json [ABL2/study.json ...]
                            [--out FILE]

A study directory may be given instead of its study.json. For every ablation
study and every cell (geometry x mode) it prints the mean delta_rms over the
replicates with its 95 % Student t interval, and the change against the
baseline: the mean of the paired differences (replicate k of the ablation
minus replicate k of the baseline) with its 95 % t interval. Pairing needs the
same replicate seeds (same config seed and replicate count), so each
difference sees the same hands, cameras and digitizer draws; a study with other
seeds is an error. A change whose interval excludes 0 is marked with '*'.
Cells an ablation did not run are '-'. Markdown goes to stdout (or --out,
written atomically). Python standard library only.
"""

import argparse
import math
import os
import sys

from study_io import emit, read_study

# Two-sided 95 % Student t quantiles t_{0.975, df}, df = 1..30 (standard tables).
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
        2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
        2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042]

GEOMETRY_ORDER = {"cuboid": 0, "half_sphere": 1}
MODE_ORDER = {"PCM": 0, "EM": 1, "SM": 2}


def t975(df):
    if df < 1:
        raise ValueError("t interval needs at least two replicates")
    if df <= len(T975):
        return T975[df - 1]
    # Cornish-Fisher expansion about the normal quantile; < 1e-3 off for df > 30.
    z = 1.959964
    return z + (z ** 3 + z) / (4 * df) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * df ** 2)


def mean_ci(values):
    """Mean and 95 % t interval of a list of at least two numbers."""
    n = len(values)
    m = sum(values) / n
    if n < 2:
        return m, float("nan"), float("nan")
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    h = t975(n - 1) * sd / math.sqrt(n)
    return m, m - h, m + h


def load_study(path):
    path, study = read_study(path, "ablation_table.py")
    for key in ("config", "replicate_seeds", "cells"):
        if key not in study:
            sys.exit(f"ablation_table.py: {path}: no field '{key}' (not a study.json?)")
    cells = {}
    for c in study["cells"]:
        means = c.get("replicate_means_mm")
        if not isinstance(means, list) or any(not isinstance(v, (int, float)) for v in means):
            sys.exit(f"ablation_table.py: {path}: cell {c.get('geometry')} {c.get('mode')}: "
                     "'replicate_means_mm' must be a list of numbers")
        cells[(c["geometry"], c["mode"])] = [float(v) for v in means]
    return {"path": path, "name": study["config"].get("name", path),
            "seeds": study["replicate_seeds"], "cells": cells}


def fmt_ci(m, lo, hi, signed=False):
    f = "{:+.3f}" if signed else "{:.3f}"
    if math.isnan(lo):
        return f.format(m)
    return (f + " [" + f + ", " + f + "]").format(m, lo, hi)


def build(baseline, ablations):
    keys = sorted(baseline["cells"], key=lambda k: (GEOMETRY_ORDER.get(k[0], 9),
                                                   MODE_ORDER.get(k[1], 9), k))
    header = "| study | " + " | ".join(f"{g} {m}" for g, m in keys) + " |"
    rule = "|---|" + "---|" * len(keys)
    means = [header, rule]
    deltas = [header, rule]

    def mean_row(study, suffix=""):
        out = []
        for k in keys:
            v = study["cells"].get(k)
            out.append(fmt_ci(*mean_ci(v)) if v else "-")
        return f"| {study['name']}{suffix} | " + " | ".join(out) + " |"

    means.append(mean_row(baseline, " (baseline)"))
    for a in ablations:
        if a["seeds"] != baseline["seeds"]:
            sys.exit(f"ablation_table.py: {a['path']}: replicate seeds {a['seeds']} differ from "
                     f"the baseline's {baseline['seeds']}: the replicates cannot be paired "
                     "(run both with the same config seed and --replicates)")
        means.append(mean_row(a))
        out = []
        for k in keys:
            v = a["cells"].get(k)
            if not v:
                out.append("-")
                continue
            d = [x - y for x, y in zip(v, baseline["cells"][k])]
            m, lo, hi = mean_ci(d)
            mark = "*" if not math.isnan(lo) and (lo > 0 or hi < 0) else ""
            out.append(fmt_ci(m, lo, hi, signed=True) + mark)
        deltas.append(f"| {a['name']} | " + " | ".join(out) + " |")
    r = len(baseline["seeds"])
    return ("Mean delta_rms (mm) over the replicates, 95 % t interval "
            f"({r} replicates):\n\n" + "\n".join(means) +
            "\n\nChange against the baseline (mm): mean paired difference, 95 % t interval; "
            "'*' = the interval excludes 0:\n\n" + "\n".join(deltas) + "\n")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--baseline", required=True, help="study.json (or its directory) of paper.json")
    p.add_argument("studies", nargs="+", help="study.json (or directories) of the ablations")
    p.add_argument("--out", help="write the Markdown here instead of stdout")
    args = p.parse_args()
    baseline = load_study(args.baseline)
    text = build(baseline, [load_study(s) for s in args.studies])
    emit(text, args.out)


if __name__ == "__main__":
    main()
