#!/usr/bin/env python3
"""scripts/ablation_table.py against hand-computed intervals (t_{0.975,2} = 4.303)."""

import json
import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts",
                      "ablation_table.py")


def study(name, seeds, cells):
    return {"config": {"name": name}, "replicate_seeds": seeds,
            "cells": [{"geometry": g, "mode": m, "replicate_means_mm": v}
                      for (g, m), v in cells.items()]}


class AblationTableTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def write(self, name, content):
        d = os.path.join(self.dir.name, name)
        os.makedirs(d)
        with open(os.path.join(d, "study.json"), "w") as f:
            json.dump(content, f)
        return d

    def run_script(self, *args):
        return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)

    def test_means_intervals_and_paired_changes(self):
        base = self.write("base", study("paper", [7, 8, 9], {
            ("half_sphere", "SM"): [0.40, 0.40, 0.40],
            ("cuboid", "PCM"): [0.50, 0.52, 0.54],
            ("cuboid", "SM"): [0.20, 0.21, 0.22]}))
        abl = self.write("abl", study("tremor_0", [7, 8, 9], {
            ("cuboid", "PCM"): [0.40, 0.43, 0.43],
            ("cuboid", "SM"): [0.21, 0.20, 0.22],
            ("half_sphere", "SM"): [0.30, 0.30, 0.30]}))
        out = os.path.join(self.dir.name, "table.md")
        r = self.run_script("--baseline", base, abl, "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            text = f.read()
        # Columns in geometry and mode order.
        self.assertIn("| study | cuboid PCM | cuboid SM | half_sphere SM |", text)
        # 0.52 +- 4.303 * 0.02 / sqrt(3) = 0.52 +- 0.0497.
        self.assertIn("| paper (baseline) | 0.520 [0.470, 0.570] | 0.210 [0.185, 0.235] | 0.400 [0.400, 0.400] |",
                      text)
        # Paired: d = -0.10, -0.09, -0.11: -0.1 +- 4.303 * 0.01 / sqrt(3) = -0.1 +- 0.0248;
        # cuboid SM: d = 0.01, -0.01, 0: 0 +- 0.0248, not marked; sphere: exactly -0.1.
        self.assertIn("| tremor_0 | -0.100 [-0.125, -0.075]* | +0.000 [-0.025, +0.025] | "
                      "-0.100 [-0.100, -0.100]* |", text)

    def test_cells_not_run_are_dashes(self):
        base = self.write("base", study("paper", [1, 2], {
            ("cuboid", "PCM"): [0.5, 0.6], ("cuboid", "SM"): [0.2, 0.3]}))
        abl = self.write("abl", study("sm", [1, 2], {("cuboid", "SM"): [0.25, 0.25]}))
        r = self.run_script("--baseline", base, abl)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("| sm | - | ", r.stdout)

    def test_unpaired_seeds_are_an_error_naming_the_file(self):
        base = self.write("base", study("paper", [1, 2], {("cuboid", "PCM"): [0.5, 0.6]}))
        abl = self.write("abl", study("x", [1, 3], {("cuboid", "PCM"): [0.5, 0.6]}))
        r = self.run_script("--baseline", base, abl)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(os.path.join(abl, "study.json"), r.stderr)
        self.assertIn("cannot be paired", r.stderr)

    def test_not_a_study_is_an_error(self):
        base = self.write("base", {"trials": []})
        r = self.run_script("--baseline", base, base)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no field 'config'", r.stderr)


if __name__ == "__main__":
    unittest.main()
