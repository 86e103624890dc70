#!/usr/bin/env python3
"""Agreement of libhmd's poses with libsurvive's stored POSE lines in a .rec.

pose_agree.py REC POSES.csv [UNTIL_S]
  REC: a libsurvive .rec(.gz) with POSE lines (t_s dev POSE x y z qw qx qy qz)
  POSES: hmd-replay REC --poses (or --light-poses) CSV: t_ns,ticks,px,py,pz,qw,qx,qy,qz,...
  UNTIL_S: compare only before this recording time; default: before the first
  gyro sample over 10 rad/s (the yank), less 0.2 s.
The two have different world frames (libsurvive's is its base station's; libhmd's
the headset's start): libsurvive's positions are rigidly aligned onto ours (Kabsch,
rotation + translation, no scale) over the compared stretch; orientation is compared
after the same world rotation, with the constant head-frame offset between the two
(libsurvive's object frame against the headset frame) removed by its mean. A
cross-check, not ground truth: both have errors. Prints one line."""
import sys, csv, gzip, numpy as np
from scipy.spatial.transform import Rotation as R

def opn(p):
    return gzip.open(p, 'rt') if p.endswith('.gz') else open(p)

def main():
    rec, pcsv = sys.argv[1], sys.argv[2]
    until = float(sys.argv[3]) if len(sys.argv) > 3 else None
    it, ik, gy, poses = [], [], [], []
    for line in opn(rec):
        f = line.split()
        if len(f) >= 14 and f[2] == 'i':
            it.append(float(f[0])); ik.append(int(f[4]))
            gy.append(np.linalg.norm([float(x) for x in f[8:11]]))
        elif len(f) >= 10 and f[2] == 'POSE':
            poses.append([float(x) for x in (f[0], *f[3:10])])
    if not poses or not it:
        print('no POSE or IMU lines'); sys.exit(1)
    it, ik, gy = np.array(it), np.array(ik, dtype=np.int64), np.array(gy)
    ik = np.concatenate([[0], np.cumsum(((np.diff(ik) + 2**31) % 2**32) - 2**31)]) + ik[0]
    if until is None:
        # the rec's gyro is raw counts: 2000 deg/s full scale over 32768
        w = gy * (2000.0 / 32768.0) * np.pi / 180
        fast = np.nonzero(w > 10.0)[0]
        until = (it[fast[0]] if len(fast) else it[-1]) - 0.2
    S = np.array(poses)
    rows = [r for r in csv.reader(open(pcsv)) if r and r[0].lstrip('-').isdigit()]
    ours_k = np.array([int(r[1]) for r in rows], dtype=np.int64)
    ours_p = np.array([[float(x) for x in r[2:5]] for r in rows])
    ours_q = np.array([[float(r[6]), float(r[7]), float(r[8]), float(r[5])] for r in rows])
    # libsurvive's time -> ticks through the IMU lines, then our nearest pose
    sk = np.interp(S[:, 0], it, ik.astype(float))
    m = (S[:, 0] < until) & (S[:, 0] > it[0])
    j = np.clip(np.searchsorted(ours_k, sk[m]), 1, len(ours_k) - 1)
    j = np.where(np.abs(ours_k[j - 1] - sk[m]) < np.abs(ours_k[j] - sk[m]), j - 1, j)
    close = np.abs(ours_k[j] - sk[m]) < 48000 * 5
    A, B = S[m][close, 1:4], ours_p[j[close]]
    if len(A) < 20:
        print('too few matched poses (%d)' % len(A)); sys.exit(1)
    ca, cb = A.mean(0), B.mean(0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    Rm = Vt.T @ np.diag([1, 1, d]) @ U.T
    e = np.linalg.norm(B - ((A - ca) @ Rm.T + cb), axis=1) * 1e3
    qs = R.from_matrix(Rm) * R.from_quat(S[m][close][:, [5, 6, 7, 4]])
    qo = R.from_quat(ours_q[j[close]])
    off = (qs.inv() * qo).mean()
    ang = np.degrees(((qs * off).inv() * qo).magnitude())
    span = np.ptp(B, axis=0)
    print(f"matched {len(A)} poses before {until:.2f} s (libhmd span {span[0]*1e3:.0f}/{span[1]*1e3:.0f}/"
          f"{span[2]*1e3:.0f} mm): position after rigid alignment RMS {np.sqrt((e**2).mean()):.2f} mm, "
          f"p99 {np.percentile(e, 99):.2f} mm; orientation RMS {np.sqrt((ang**2).mean()):.3f} deg, "
          f"p99 {np.percentile(ang, 99):.3f} deg")

if __name__ == '__main__':
    main()
