#!/usr/bin/env python3
"""Permutation test of the user-to-trial assignment of a study (docs/experiment.md).

Usage:
  scripts/permutation_test.py STUDY/study.json [--out FILE]

The simulated experiment runs the paper's trial k of every cell with operator
profile k (`"trials"` of study.json: per geometry, mode and trial the operator
and the mean delta_rms over the replicates beside the paper's delta_rms of that
trial). If the profiles capture how the paper's users differed, the observed
assignment should match the paper's per-trial values better than the other
assignments of the same profiles to the trials. Statistic, per table
(geometry): S(sigma) = sum over modes and trials k of
(simulated[profile sigma(k)] - paper[trial k])^2, for every permutation sigma of
the table's trials (the same sigma for all modes: a profile is one user in
every mode). The one-sided p value is the fraction of permutations with
S(sigma) <= S(observed), the observed one included; for both tables together
the permutations of the two tables combine (3! x 3! = 36 with three trials),
with S the sum of the two tables'. With three users the smallest possible p is
1/6 per table and 1/36 for both: the test can show that an assignment is not
better than chance, never strong evidence that it is. Markdown goes to stdout
(or --out, written atomically). Python standard library only.
"""

import argparse
import itertools
import os
import sys

from study_io import emit, read_study

MODE_ORDER = {"PCM": 0, "EM": 1, "SM": 2}


def fail(message):
    sys.exit(f"permutation_test.py: {message}")


def load_tables(path):
    """{geometry: {"trials": [k...], "profile": {k: name}, "sim": {(mode, k): v},
    "paper": {(mode, k): v}}} from a study.json."""
    path, study = read_study(path, "permutation_test.py")
    if not isinstance(study.get("trials"), list) or not study["trials"]:
        fail(f"{path}: no field 'trials' with per-trial results (not a study.json?)")
    tables = {}
    for i, t in enumerate(study["trials"]):
        where = f"{path}: trials[{i}]"
        for key, kind in (("geometry", str), ("mode", str), ("trial", int), ("operator", str),
                          ("mean_rms_mm", (int, float)), ("paper_rms_mm", (int, float))):
            if not isinstance(t.get(key), kind) or isinstance(t.get(key), bool):
                fail(f"{where}: '{key}' missing or not a {getattr(kind, '__name__', 'number')}")
        g = tables.setdefault(t["geometry"], {"profile": {}, "sim": {}, "paper": {}})
        k = t["trial"]
        if g["profile"].setdefault(k, t["operator"]) != t["operator"]:
            fail(f"{where}: trial {k} of {t['geometry']} runs profile '{t['operator']}' here "
                 f"and '{g['profile'][k]}' in another mode: the assignment is not one user per trial")
        cell = (t["mode"], k)
        if cell in g["sim"]:
            fail(f"{where}: {t['geometry']} {t['mode']} trial {k} is listed twice")
        g["sim"][cell] = float(t["mean_rms_mm"])
        g["paper"][cell] = float(t["paper_rms_mm"])
    for geometry, g in tables.items():
        g["trials"] = sorted(g["profile"])
        modes = sorted({m for m, _ in g["sim"]}, key=lambda m: (MODE_ORDER.get(m, 9), m))
        g["modes"] = modes
        missing = [(m, k) for m in modes for k in g["trials"] if (m, k) not in g["sim"]]
        if missing:
            fail(f"{path}: {geometry}: mode {missing[0][0]} has no trial {missing[0][1]}: "
                 "every mode needs the same trials")
    return path, tables


def statistic(g, sigma):
    """S for the assignment trial trials[i] <- profile of trial sigma[i]."""
    return sum((g["sim"][(m, sigma[i])] - g["paper"][(m, k)]) ** 2
               for m in g["modes"] for i, k in enumerate(g["trials"]))


def test_table(g):
    observed = statistic(g, g["trials"])
    values = [statistic(g, list(p)) for p in itertools.permutations(g["trials"])]
    return observed, values


def p_value(observed, values):
    # A relative tolerance, so that a permutation equal to the observed one in
    # exact arithmetic (e.g. two identical profiles swapped) counts as equal.
    tol = 1e-12 * max(1.0, abs(observed))
    return sum(v <= observed + tol for v in values) / len(values)


def build(path, tables):
    order = sorted(tables, key=lambda name: (name != "cuboid", name != "half_sphere", name))
    lines = [f"Permutation test of the user-to-trial assignment ({path}):", "",
             "| table | assignment (trial: profile) | S observed (mm^2) | best S (mm^2) | "
             "permutations | p |", "|---|---|---|---|---|---|"]
    combined_obs = 0.0
    combined = [0.0]
    for name in order:
        g = tables[name]
        observed, values = test_table(g)
        assignment = ", ".join(f"{k}: {g['profile'][k]}" for k in g["trials"])
        lines.append(f"| {name} | {assignment} | {observed:.5f} | {min(values):.5f} | "
                     f"{len(values)} | {p_value(observed, values):.3f} |")
        combined_obs += observed
        combined = [a + b for a in combined for b in values]
    if len(order) > 1:
        lines.append(f"| all ({' + '.join(order)}) | as above | {combined_obs:.5f} | "
                     f"{min(combined):.5f} | {len(combined)} | "
                     f"{p_value(combined_obs, combined):.3f} |")
    lines.append("")
    lines.append("p = fraction of the permutations (the observed one included) whose S is at "
                 "most the observed S; S = sum over modes and trials of (simulated mean "
                 "delta_rms - paper delta_rms)^2.")
    return "\n".join(lines) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study", help="study.json (or its directory) of `atc study`")
    p.add_argument("--out", help="write the Markdown here instead of stdout")
    args = p.parse_args()
    text = build(*load_tables(args.study))
    emit(text, args.out)


if __name__ == "__main__":
    main()
