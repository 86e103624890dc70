#!/usr/bin/env python3
"""VQF reference for hmd-bench predict (bench only; never a build or test
dependency).

Runs VQF (Laidig & Seel, "VQF: Highly accurate IMU orientation estimation
with bias estimation and magnetic disturbance rejection", Information Fusion
2023; PyPI package `vqf`) in its 6-D form (gyro + accelerometer, with its
rest detection and gyro bias estimation, default parameters) on the
synthetic scenes that hmd-bench predict writes, and reports its inclination
error against the ground truth.

Input: one CSV per scene (the file name without .csv is the scene name),
columns t_s,gx,gy,gz,ax,ay,az,qw,qx,qy,qz,score: gyro in rad/s and specific
force in m/s^2 in the headset frame (x right, y up, z back), the true
orientation headset->world (world y up), score 1 where the sample counts
(a real sample after the warmup; 0 on rows that fill gaps so that VQF sees
the fixed rate it assumes).

Frames: VQF's earth frame is z up, ours is y up. Inclination error depends
only on the gravity direction in the sensor frame, so the two are compared
there: VQF's up is q6D^-1 (0,0,1) q6D, the truth's is T^-1 (0,1,0) T (and
hmd's fusion, in bench_predict.c, q^-1 (0,1,0) q). The error is the angle
between the two unit vectors; RMS and p99 (the sorted value at
floor(0.99 (n-1)), as predict_eval.c) over the scored samples.

Usage: vqf_reference.py [--full] [--out RESULT.csv] SCENE.csv...
Writes scene,incl_rms_deg,incl_p99_deg,update_ns (ns per sample of VQF's
compiled updateBatch), with --full also incl_mean_deg,incl_max_deg (the
BROAD trials, tools/lib/bench_broad.c), and prints the same table.
"""
import argparse
import csv
import math
import os
import sys
import time

import numpy as np
from vqf import VQF


def up_from_vqf(q):
    """Earth z (VQF's up) in the sensor frame: third row of R(q)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)


def up_from_truth(q):
    """World y (our up) in the headset frame: second row of R(q)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1)


def run(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=float)
    t = data[:, 0]
    gyr = np.ascontiguousarray(data[:, 1:4])
    acc = np.ascontiguousarray(data[:, 4:7])
    truth = data[:, 7:11]
    score = data[:, 11] > 0.5
    ts = float(np.median(np.diff(t)))
    v = VQF(ts)
    t0 = time.perf_counter_ns()
    out = v.updateBatch(gyr, acc)
    ns = (time.perf_counter_ns() - t0) / len(t)
    a = up_from_vqf(out["quat6D"])[score]
    b = up_from_truth(truth)[score]
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    cr = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.sum(a * b, axis=1)
    e = np.degrees(np.arctan2(cr, dot))
    e.sort()
    rms = math.sqrt(float(np.mean(e * e)))
    p99 = float(e[int(0.99 * (len(e) - 1))])
    return rms, p99, ns, float(np.mean(e)), float(e[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", help="result CSV")
    ap.add_argument("--full", action="store_true", help="also the mean and max error")
    ap.add_argument("scenes", nargs="+")
    args = ap.parse_args()
    res = []
    for p in args.scenes:
        name = os.path.basename(p)
        if name.endswith(".csv"):
            name = name[:-4]
        rms, p99, ns, mean, mx = run(p)
        res.append((name, rms, p99, ns, mean, mx))
    if args.full:
        lines = ["scene,incl_rms_deg,incl_p99_deg,update_ns,incl_mean_deg,incl_max_deg"]
        lines += ["%s,%.6g,%.6g,%.1f,%.6g,%.6g" % r for r in res]
    else:
        lines = ["scene,incl_rms_deg,incl_p99_deg,update_ns"]
        lines += ["%s,%.6g,%.6g,%.1f" % r[:4] for r in res]
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    for r in res:
        print("vqf %-16s inclination %.4f deg RMS, p99 %.4f deg, %.0f ns/sample" % r[:4],
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
