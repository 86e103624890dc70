#!/usr/bin/env python3
"""broad_to_rec: a BROAD trial -> a Valve Index recording that hmd-replay reads.

BROAD (Laidig, Caruso, Cereatti, Seel, Data 6(7), 2021; CC BY 4.0) gives per
sample an IMU's gyro (rad/s) and accelerometer (m/s^2) at 285.714 Hz with an
optical orientation (IMU -> ENU world, NaN where the markers were lost) and a
`movement` flag. This writes, per trial, into OUT:

  NAME.rec.gz        libsurvive-style: the Index CONFIG of CONFIG_REC with its
                     IMU calibration zeroed (bias 0, scale 1), then one `i` line
                     per sample: raw counts at +-4 g / +-500 deg/s, rounded and
                     clipped to int16 (a real sensor clips there), 48 MHz ticks
                     from 1000 (uint32, wrapping), seq = sample mod 256. The raw
                     axes are the inverse of the Index's remap (driver/vive/
                     vive_variant.c: head = -(raw[1], raw[0], raw[2])), so
                     libhmd's headset frame is BROAD's IMU frame.
  NAME.truth.csv.gz  ticks,qw,qx,qy,qz,moving for every sample with optical
                     truth (IMU -> z-up world), what
                     ../shared/tools/inclination_score.py reads.

Input: BROAD's data_hdf5/NAME.hdf5 (needs h5py) or data_mat/NAME.mat (needs
scipy); the two hold the same numbers. Bad input exits 2 with the file and
what is wrong; nothing is written for it.
"""
import argparse
import gzip
import json
import math
import os
import sys

G = 9.80665
RAW_FULL = 32768.0
ACC_COUNT = 4.0 * G / RAW_FULL                    # m/s^2 per count at +-4 g
GYRO_COUNT = 500.0 * math.pi / 180.0 / RAW_FULL   # rad/s per count at +-500 deg/s
TICK_HZ = 48e6
FIRST_TICKS = 1000
FIRST_T_S = 0.001
CONFIG_T_S = 0.0001
NEEDED = ("imu_acc", "imu_gyr", "opt_quat", "movement")


class BroadError(Exception):
    pass


def default_config():
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.join(here, "..", "..", "shared", "captures", "index-yank-up-down.rec.gz")


def load_trial(path, np):
    """-> dict of NEEDED arrays plus 'rate'; BroadError saying what is wrong."""
    ext = os.path.splitext(path)[1].lower()
    if not os.path.isfile(path):
        raise BroadError(f"{path}: no such file")
    if ext == ".hdf5" or ext == ".h5":
        try:
            import h5py
        except ImportError:
            raise BroadError(f"{path}: reading .hdf5 needs h5py (pip install h5py), "
                             "or pass BROAD's data_mat/ variant of the trial")
        try:
            with h5py.File(path, "r") as f:
                missing = [k for k in NEEDED if k not in f]
                if missing:
                    raise BroadError(f"{path}: not a BROAD trial: no dataset {', '.join(missing)}")
                d = {k: np.asarray(f[k][()]) for k in NEEDED}
                rate = f.attrs.get("sampling_rate")
        except OSError as e:
            raise BroadError(f"{path}: not a readable HDF5 file ({e})")
    elif ext == ".mat":
        try:
            import scipy.io
        except ImportError:
            raise BroadError(f"{path}: reading .mat needs scipy (pip install scipy)")
        try:
            m = scipy.io.loadmat(path)
        except Exception as e:  # scipy raises ValueError, TypeError, MatReadError...
            raise BroadError(f"{path}: not a readable .mat file ({e})")
        missing = [k for k in NEEDED if k not in m]
        if missing:
            raise BroadError(f"{path}: not a BROAD trial: no variable {', '.join(missing)}")
        d = {k: np.asarray(m[k]) for k in NEEDED}
        rate = m.get("sampling_rate")
    else:
        raise BroadError(f"{path}: expected BROAD's .hdf5 or .mat, got '{ext or 'no extension'}'")
    if rate is None:
        raise BroadError(f"{path}: no sampling_rate")
    d["rate"] = float(np.asarray(rate).ravel()[0])
    n = d["imu_acc"].shape[0] if d["imu_acc"].ndim == 2 else -1
    want = {"imu_acc": (n, 3), "imu_gyr": (n, 3), "opt_quat": (n, 4)}
    for k, shape in want.items():
        if d[k].shape != shape:
            raise BroadError(f"{path}: {k} has shape {d[k].shape}, expected {shape} "
                             "(N samples, as imu_acc)")
    d["movement"] = d["movement"].reshape(-1)
    if n < 1 or d["movement"].shape[0] != n:
        raise BroadError(f"{path}: movement has {d['movement'].shape[0]} entries for {n} samples")
    if not (np.all(np.isfinite(d["imu_acc"])) and np.all(np.isfinite(d["imu_gyr"]))):
        raise BroadError(f"{path}: imu_acc or imu_gyr holds a non-finite value")
    step = TICK_HZ / d["rate"] if d["rate"] > 0 else 0.0
    if not (math.isfinite(step) and step >= 1 and abs(step - round(step)) < 1e-6):
        raise BroadError(f"{path}: sampling_rate {d['rate']} Hz is not 48 MHz / an integer")
    d["step"] = int(round(step))
    return d


def index_config(config_rec):
    """The headset CONFIG json of an Index .rec.gz, IMU calibration zeroed."""
    try:
        with gzip.open(config_rec, "rt") as f:
            for line in f:
                parts = line.split(None, 3)
                if len(parts) == 4 and parts[2] == "CONFIG":
                    j = json.loads(parts[3])
                    if j.get("device_class") == "hmd":
                        imu = j["imu"]
                        imu["acc_bias"] = [0, 0, 0]
                        imu["acc_scale"] = [1, 1, 1]
                        imu["gyro_bias"] = [0, 0, 0]
                        imu["gyro_scale"] = [1, 1, 1]
                        return parts[1], json.dumps(j)
    except (OSError, EOFError, ValueError, KeyError) as e:
        raise BroadError(f"{config_rec}: cannot read its headset CONFIG ({e})")
    raise BroadError(f"{config_rec}: no headset CONFIG line (device_class hmd)")


def to_counts(v, per_count, np):
    """SI in BROAD's (= libhmd headset) frame -> raw Index sensor counts, clipped.
    Kept as floats: libsurvive's .rec writes counts as %f, -0 included."""
    raw = -v[:, [1, 0, 2]] / per_count
    return np.clip(np.rint(raw), -32768.0, 32767.0)


def convert(path, out_dir, config, np):
    """config: {'path': REC} on the first call; the parsed CONFIG is kept in it,
    read only once a trial has loaded (bad input is refused without it)."""
    d = load_trial(path, np)
    if "json" not in config:
        config["device"], config["json"] = index_config(config["path"])
    device, config_json = config["device"], config["json"]
    name = os.path.splitext(os.path.basename(path))[0]
    acc = to_counts(d["imu_acc"], ACC_COUNT, np)
    gyro = to_counts(d["imu_gyr"], GYRO_COUNT, np)
    n = acc.shape[0]
    k = np.arange(n, dtype=np.int64)
    ticks = (FIRST_TICKS + k * d["step"]) % (1 << 32)
    dt = d["step"] / TICK_HZ
    # Saturated as the driver flags it (vive_calibrate.c): a count at an int16 end.
    ends = lambda c: (c == 32767) | (c == -32768)
    sat = int(np.count_nonzero(np.any(ends(acc) | ends(gyro), axis=1)))
    rec = os.path.join(out_dir, name + ".rec.gz")
    truth = os.path.join(out_dir, name + ".truth.csv.gz")
    with gzip.open(rec, "wt") as f:
        f.write(f"{CONFIG_T_S:.6f} {device} CONFIG {config_json}\n")
        for i in range(n):
            a, g = acc[i], gyro[i]
            f.write(f"{FIRST_T_S + i * dt:.6f} {device} i 3 {ticks[i]} "
                    f"{a[0]:.6f} {a[1]:.6f} {a[2]:.6f} {g[0]:.6f} {g[1]:.6f} {g[2]:.6f}  "
                    f"0.000000 0.000000 0.000000 {i % 256}\n")
    q = d["opt_quat"]
    ok = np.all(np.isfinite(q), axis=1)
    with gzip.open(truth, "wt") as f:
        f.write("ticks,qw,qx,qy,qz,moving\n")
        for i in np.nonzero(ok)[0]:
            f.write(f"{ticks[i]},{q[i, 0]:.7f},{q[i, 1]:.7f},{q[i, 2]:.7f},{q[i, 3]:.7f},"
                    f"{int(bool(d['movement'][i]))}\n")
    print(f"{name}: {n} samples at {d['rate']:.3f} Hz, {sat} saturated, "
          f"{int(ok.sum())} with truth ({int(np.count_nonzero(d['movement'][ok]))} moving) "
          f"-> {rec}")
    return 0


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trials", nargs="+", help="BROAD data_hdf5/NAME.hdf5 or data_mat/NAME.mat")
    ap.add_argument("--out", required=True, help="directory for NAME.rec.gz and NAME.truth.csv.gz")
    ap.add_argument("--config", default=default_config(),
                    help="an Index .rec.gz whose headset CONFIG is used "
                    "(default ../shared/captures/index-yank-up-down.rec.gz)")
    a = ap.parse_args(argv)
    try:
        import numpy as np
    except ImportError:
        print("broad_to_rec: needs numpy (pip install numpy)", file=sys.stderr)
        return 2
    try:
        if not os.path.isdir(a.out):
            raise BroadError(f"{a.out}: output directory does not exist")
        config = {"path": a.config}
        for t in a.trials:
            convert(t, a.out, config, np)
    except BroadError as e:
        print(f"broad_to_rec: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"broad_to_rec: cannot write into {a.out}: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
