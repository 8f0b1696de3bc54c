#!/usr/bin/env python3
"""Regenerates the example calibration of the table-top config.

Writes synthetic tracker records from a known ground truth plus noise
(deterministic seed), then makes datasets/hw/calibration/cal.json from them with the
`atc calibrate` commands, as a user would with real records:

  pivot.csv     device-marker poses X_WD (t_s,qw,qx,qy,qz,x_mm,y_mm,z_mm) while
                the burr centre rests in a divot: truth p_DH_D (key r_A_mm) =
                TIP_D, 60 poses tilted up to 30 deg about random axes, 0.05 mm
                noise per axis.
  register.csv  point pairs (x_A_mm,y_A_mm,z_A_mm,x_C_mm,y_C_mm,z_C_mm): the 8
                corners and the centre of a 20 mm cube in stage coordinates C,
                measured by the tracker in the device-marker frame D (the paper's
                A, as in the column names) with 0.03 mm noise per axis.

Usage (from the repository root, after building atc):
  python3 datasets/hw/calibration/make_example.py build/release/app/atc
"""
import math
import random
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
TIP_D = (8.0, -25.0, 152.0)          # burr centre in the device marker, mm
PIVOT_W = (40.0, -20.0, 1100.0)      # divot in the camera frame, mm
X_CD_AXIS, X_CD_ANGLE_DEG = (0.2, 0.3, 0.93), 35.0
X_CD_T = (-120.0, 45.0, -980.0)      # mm
BURR_RADIUS_MM = "2.5"
HOMING_OFFSETS_MM = "-14,-14,-14"    # the simulated stage's limit switches


def quat_axis_angle(axis, angle):
    n = math.sqrt(sum(a * a for a in axis))
    s = math.sin(angle / 2) / n
    return (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def rotate(q, v):
    w, x, y, z = q
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return tuple(sum(r[i][j] * v[j] for j in range(3)) for i in range(3))


def main():
    atc = sys.argv[1] if len(sys.argv) > 1 else "build/release/app/atc"
    rng = random.Random(20240501)
    rows = ["t_s,qw,qx,qy,qz,x_mm,y_mm,z_mm"]
    base = quat_axis_angle((1.0, 0.0, 0.0), math.pi)  # marker facing the camera
    for i in range(60):
        heading = rng.uniform(0, 2 * math.pi)
        tilt = math.radians(rng.uniform(5, 30))
        q = quat_mul(quat_axis_angle((math.cos(heading), math.sin(heading), 0.0), tilt), base)
        q = quat_mul(q, quat_axis_angle((0.0, 0.0, 1.0), rng.uniform(-0.5, 0.5)))
        tip = rotate(q, TIP_D)
        p = [PIVOT_W[k] - tip[k] + rng.gauss(0, 0.05) for k in range(3)]
        rows.append(f"{0.05 * i:.3f},{q[0]:.9f},{q[1]:.9f},{q[2]:.9f},{q[3]:.9f},"
                    f"{p[0]:.4f},{p[1]:.4f},{p[2]:.4f}")
    (HERE / "pivot.csv").write_text("\n".join(rows) + "\n")

    q_cd = quat_axis_angle(X_CD_AXIS, math.radians(X_CD_ANGLE_DEG))
    q_dc = (q_cd[0], -q_cd[1], -q_cd[2], -q_cd[3])
    rows = ["x_A_mm,y_A_mm,z_A_mm,x_C_mm,y_C_mm,z_C_mm"]
    corners = [(sx * 10.0, sy * 10.0, sz * 10.0) for sx in (-1, 1) for sy in (-1, 1)
               for sz in (-1, 1)] + [(0.0, 0.0, 0.0)]
    for c in corners:
        a = rotate(q_dc, tuple(c[k] - X_CD_T[k] for k in range(3)))
        a = [a[k] + rng.gauss(0, 0.03) for k in range(3)]
        rows.append(f"{a[0]:.4f},{a[1]:.4f},{a[2]:.4f},{c[0]:.4f},{c[1]:.4f},{c[2]:.4f}")
    (HERE / "register.csv").write_text("\n".join(rows) + "\n")

    cal = str(HERE / "cal.json")
    for args in (["pivot", str(HERE / "pivot.csv"), "--out", cal],
                 ["register", str(HERE / "register.csv"), "--calibration", cal],
                 ["burr", "--radius-mm", BURR_RADIUS_MM, "--calibration", cal],
                 ["homing", "--offsets-mm", HOMING_OFFSETS_MM, "--calibration", cal]):
        subprocess.run([atc, "calibrate"] + args, check=True)


if __name__ == "__main__":
    main()
