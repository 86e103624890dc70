#!/usr/bin/env python3
"""Score libhmd's 6-DoF poses against an hmd-synth ground truth.

pose_truth.py TRUTH.csv POSES.csv [--skip S] [--horizon-ms MS] [--tracked-only]
                                  [--align positions|orientations|none] [--rows OUT.csv]
  TRUTH:  hmd-synth's truth CSV (its imu rows: ticks_unwrapped, q, pos_*).
  POSES:  one of hmd-replay's CSVs:
          --poses / --light-poses  t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,...
                                   (the pose at its own ticks);
          --predict MS --csv       t_ns,ticks,...,pw,px,py,pz,...,flags,ppx,ppy,ppz
                                   (the pose predicted for ticks + MS: pass
                                   --horizon-ms MS; orientation pw..pz, position pp*).
  --skip S        leave out the first S seconds after the first scored row (default 2)
  --tracked-only  score only rows whose flags have HMD_POSE_POSITION_TRACKED (1<<5)
                  (--poses CSVs; a --predict CSV's flags are the orientation
                  fusion's, so there --skip must cover the time before the light
                  makes a world, when the position is the neck model's)
  --align A       how the two worlds are aligned: positions (default; Kabsch on the
                  positions, as trajectory error is usually scored), orientations
                  (the world rotation from the mean rotation between the
                  orientations, the translation from the positions: steadier when
                  the head turns more than it moves, as on a fast turn; the line's
                  spread says how far the positions range), none (the truth's frame)
  --rows OUT      per-row errors: t_s,pos_err_mm,ori_err_deg,flags

The truth's world and libhmd's (origin at the headset's start, y up from gravity)
differ by a rigid transform that no capture carries, so by default libhmd's positions
are rigidly aligned onto the truth's (Kabsch: rotation + translation, no scale) over
the scored rows; orientation is compared after the same world rotation (for a
--predict CSV, whose orientation is the orientation fusion's own world, after the
mean rotation between its orientations and the truth's). The line also
gives that rotation's tilt (the angle between the two worlds' up axes): a levelled
world has tilt near 0. Truth is interpolated to each row's time (linear position,
normalised-linear quaternion between the 1 kHz rows). Prints one line; exits 1 when
nothing could be scored."""
import argparse, csv, gzip, sys
import numpy as np
from scipy.spatial.transform import Rotation as R

TICKS_PER_S = 48e6
POSITION_TRACKED = 1 << 5


def opn(path):
    return gzip.open(path, 'rt') if path.endswith('.gz') else open(path)


def read_truth(path):
    ticks, quat, pos = [], [], []
    with opn(path) as f:
        for line in f:
            if not line.startswith('imu,'):
                continue
            v = line.rstrip('\n').split(',')
            ticks.append(int(v[2]))
            quat.append([float(x) for x in v[5:9]])
            pos.append([float(x) for x in v[-3:]])
    if not ticks:
        sys.exit('pose_truth: %s has no imu rows (not an hmd-synth truth CSV?)' % path)
    o = np.argsort(ticks, kind='stable')
    return (np.array(ticks, dtype=np.int64)[o], np.array(quat)[o], np.array(pos)[o])


def read_poses(path, horizon_ms):
    with opn(path) as f:
        rd = csv.reader(f)
        head = next(rd, None)
        if head is None:
            sys.exit('pose_truth: %s is empty' % path)
        col = {name: i for i, name in enumerate(head)}
        rows = [r for r in rd if r]
    need = ['ticks', 'flags']
    predicted = 'ppx' in col
    if predicted:
        if horizon_ms is None:
            sys.exit('pose_truth: %s is a --predict CSV: pass --horizon-ms MS' % path)
        pc, qc = ['ppx', 'ppy', 'ppz'], ['pw', 'px', 'py', 'pz']
    else:
        pc, qc = ['px', 'py', 'pz'], ['qw', 'qx', 'qy', 'qz']
    for name in need + pc + qc:
        if name not in col:
            sys.exit('pose_truth: %s has no column %s' % (path, name))
    a = np.array([[float(r[col[n]]) for n in ['ticks', 'flags'] + pc + qc] for r in rows])
    if a.size == 0:
        sys.exit('pose_truth: %s has no rows' % path)
    ticks = a[:, 0].astype(np.int64)
    if horizon_ms:
        ticks = ticks + int(round(horizon_ms * 1e-3 * TICKS_PER_S))
    return predicted, ticks, a[:, 1].astype(np.int64), a[:, 2:5], a[:, 5:9]


def interp_truth(tt, tq, tp, ticks):
    i = np.clip(np.searchsorted(tt, ticks), 1, len(tt) - 1)
    t0, t1 = tt[i - 1], tt[i]
    inside = (ticks >= tt[0]) & (ticks <= tt[-1]) & (t1 - t0 < 0.1 * TICKS_PER_S)
    w = ((ticks - t0) / np.maximum(t1 - t0, 1)).clip(0, 1)[:, None]
    p = tp[i - 1] * (1 - w) + tp[i] * w
    q0, q1 = tq[i - 1], tq[i].copy()
    q1[np.sum(q0 * q1, axis=1) < 0] *= -1
    q = q0 * (1 - w) + q1 * w
    q /= np.linalg.norm(q, axis=1)[:, None]
    return inside, q, p


def kabsch(a, b):
    """Rotation Rm and translation so that Rm @ a + t ~ b."""
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rm = vt.T @ np.diag([1, 1, d]) @ u.T
    return rm, cb - rm @ ca


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('truth')
    ap.add_argument('poses')
    ap.add_argument('--skip', type=float, default=2.0)
    ap.add_argument('--horizon-ms', type=float, default=None)
    ap.add_argument('--tracked-only', action='store_true')
    ap.add_argument('--align', choices=['positions', 'orientations', 'none'], default='positions')
    ap.add_argument('--rows')
    o = ap.parse_args()

    tt, tq, tp = read_truth(o.truth)
    predicted, ticks, flags, pp, pq = read_poses(o.poses, o.horizon_ms)
    keep = np.isfinite(pp).all(1) & np.isfinite(pq).all(1)
    if o.tracked_only:
        if predicted:
            sys.exit('pose_truth: --tracked-only: a --predict CSV has no position flags')
        keep &= (flags & POSITION_TRACKED) != 0
    inside, q_true, p_true = interp_truth(tt, tq, tp, ticks)
    keep &= inside
    if not keep.any():
        print('pose_truth: no row to score (no tracked rows inside the truth)')
        sys.exit(1)
    t_first = ticks[keep][0]
    keep &= (ticks - t_first) >= o.skip * TICKS_PER_S
    if keep.sum() < 3:
        print('pose_truth: fewer than 3 rows after --skip %.2f s' % o.skip)
        sys.exit(1)
    a, b = p_true[keep], pp[keep]
    r_pose = R.from_quat(pq[keep][:, [1, 2, 3, 0]])
    r_true = R.from_quat(q_true[keep][:, [1, 2, 3, 0]])
    if o.align == 'none':
        rm, t = np.eye(3), np.zeros(3)
    elif o.align == 'orientations':
        if predicted:
            sys.exit('pose_truth: --align orientations: a --predict CSV\'s orientation is '
                     'not in the light world')
        rm = (r_pose * r_true.inv()).mean().as_matrix()
        t = b.mean(0) - rm @ a.mean(0)
    else:
        rm, t = kabsch(a, b)
    e_mm = np.linalg.norm(b - (a @ rm.T + t), axis=1) * 1e3
    # a --predict CSV's orientation is the orientation fusion's own world (its yaw
    # is the start's): its world rotation is fitted from the orientations themselves
    r_world = R.from_matrix(rm)
    if predicted and o.align != 'none':
        r_world = (r_pose * r_true.inv()).mean()
    r_true = r_world * r_true
    e_deg = np.degrees((r_true.inv() * r_pose).magnitude())
    up = rm @ np.array([0.0, 1.0, 0.0])
    tilt = np.degrees(np.arccos(np.clip(up[1], -1, 1)))
    what = 'predicted %+g ms' % o.horizon_ms if o.horizon_ms else 'at their time'
    spread = np.sqrt(np.mean(np.sum((a - a.mean(0)) ** 2, axis=1)))
    print('pose_truth: %d rows (%s), position mm RMS %.3f p99 %.3f max %.3f; '
          'orientation deg RMS %.4f p99 %.4f; world tilt %.3f deg (aligned on %s; '
          'positions spread %.3f m)'
          % (keep.sum(), what, np.sqrt(np.mean(e_mm ** 2)), np.percentile(e_mm, 99),
             e_mm.max(), np.sqrt(np.mean(e_deg ** 2)), np.percentile(e_deg, 99), tilt,
             o.align, spread))
    if o.rows:
        ts = (ticks[keep] - tt[0]) / TICKS_PER_S
        np.savetxt(o.rows, np.column_stack([ts, e_mm, e_deg, flags[keep]]), delimiter=',',
                   fmt=['%.6f', '%.4f', '%.5f', '%d'], header='t_s,pos_err_mm,ori_err_deg,flags',
                   comments='')


if __name__ == '__main__':
    main()
