#!/usr/bin/env python3
"""scripts/permutation_test.py against hand-counted permutations."""

import json
import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts",
                      "permutation_test.py")
PROFILES = {1: "experienced", 2: "novice_a", 3: "novice_b"}


def trials(geometry, mode, sim, paper, profiles=PROFILES):
    return [{"geometry": geometry, "mode": mode, "trial": k, "operator": profiles[k],
             "mean_rms_mm": sim[k - 1], "paper_rms_mm": paper[k - 1]} for k in (1, 2, 3)]


class PermutationTestTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def write(self, rows):
        path = os.path.join(self.dir.name, "study.json")
        with open(path, "w") as f:
            json.dump({"trials": rows}, f)
        return path

    def run_script(self, *args):
        return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)

    def row(self, text, table):
        return next(line for line in text.splitlines() if line.startswith(f"| {table} |"))

    def test_observed_best_on_both_tables(self):
        # Cuboid: sim = paper + 0.01 for every trial, S = 2 modes x 3 x 1e-4 = 6e-4; any
        # other assignment moves two or three profiles by >= 0.1 and is worse.
        rows = (trials("cuboid", "PCM", [0.41, 0.51, 0.61], [0.40, 0.50, 0.60]) +
                trials("cuboid", "EM", [0.31, 0.36, 0.41], [0.30, 0.35, 0.40]) +
                trials("half_sphere", "SM", [0.30, 0.40, 0.50], [0.30, 0.40, 0.50]))
        out = os.path.join(self.dir.name, "perm.md")
        r = self.run_script(self.write(rows), "--out", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            text = f.read()
        self.assertIn("| 0.00060 | 0.00060 | 6 | 0.167 |", self.row(text, "cuboid"))
        self.assertIn("1: experienced, 2: novice_a, 3: novice_b", self.row(text, "cuboid"))
        self.assertIn("| 0.00000 | 0.00000 | 6 | 0.167 |", self.row(text, "half_sphere"))
        # Both tables: 36 combinations, only the observed one has the smallest S.
        self.assertIn("| 36 | 0.028 |", self.row(text, "all (cuboid + half_sphere)"))

    def test_reversed_assignment_is_the_worst(self):
        # Profiles 1 and 3 swapped against the paper: the observed S (2 x 0.2^2 = 0.08) is
        # the largest of the six, so p = 1; the best permutation (trial 1 <- profile 3,
        # trial 3 <- profile 1) gives 0.
        rows = trials("cuboid", "PCM", [0.6, 0.5, 0.4], [0.4, 0.5, 0.6])
        r = self.run_script(self.write(rows))
        self.assertEqual(r.returncode, 0, r.stderr)
        line = self.row(r.stdout, "cuboid")
        self.assertIn("| 0.08000 | 0.00000 | 6 | 1.000 |", line)
        self.assertNotIn("| all", r.stdout)  # One table: no combined row.

    def test_identical_profiles_tie(self):
        # Profiles 1 and 2 give the same values: swapping them gives the observed S too,
        # so two of the six permutations count.
        rows = trials("cuboid", "PCM", [0.45, 0.45, 0.6], [0.4, 0.5, 0.6])
        r = self.run_script(self.write(rows))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("| 6 | 0.333 |", self.row(r.stdout, "cuboid"))

    def test_bad_input_names_the_file_and_entry(self):
        rows = trials("cuboid", "PCM", [0.4, 0.5, 0.6], [0.4, 0.5, 0.6])
        rows += trials("cuboid", "EM", [0.4, 0.5, 0.6], [0.4, 0.5, 0.6],
                       {1: "novice_b", 2: "novice_a", 3: "experienced"})
        path = self.write(rows)
        r = self.run_script(path)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(path, r.stderr)
        self.assertIn("not one user per trial", r.stderr)

        rows = trials("cuboid", "PCM", [0.4, 0.5, 0.6], [0.4, 0.5, 0.6])
        del rows[1]["mean_rms_mm"]
        r = self.run_script(self.write(rows))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("trials[1]: 'mean_rms_mm' missing", r.stderr)

        rows = trials("cuboid", "PCM", [0.4, 0.5, 0.6], [0.4, 0.5, 0.6])[:2]
        rows += trials("cuboid", "EM", [0.4, 0.5, 0.6], [0.4, 0.5, 0.6])
        r = self.run_script(self.write(rows))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("mode PCM has no trial 3", r.stderr)

        with open(path, "w") as f:
            f.write("{")
        r = self.run_script(path)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(path, r.stderr)


if __name__ == "__main__":
    unittest.main()
