#!/bin/sh
# The command-line tools as a user runs them: hmd-synth writes a capture,
# hmd-replay summarises it, --csv and --realtime do what they say, and bad
# arguments are refused with a usage message and exit code 2.
set -u
build=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0; failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "tools-check: FAILED: $*"; }

"$build/hmd-synth" --seed 3 --profile still --seconds 2 -o "$tmp/a.pcap" >/dev/null && ok || bad "hmd-synth ran"
"$build/hmd-synth" --seed 3 --profile still --seconds 2 -o "$tmp/b.pcap" >/dev/null
cmp -s "$tmp/a.pcap" "$tmp/b.pcap" && ok || bad "hmd-synth is deterministic for a seed"

"$build/hmd-replay" --csv "$tmp/a.csv" "$tmp/a.pcap" > "$tmp/out" 2>&1 && ok || bad "hmd-replay ran"
grep -q '^device *Vive MV' "$tmp/out" && ok || bad "summary names the model"
grep -q '^spacing *median 1.000 ms' "$tmp/out" && ok || bad "summary shows 1.000 ms spacing"
n=$(sed -n 's/^samples *\([0-9]*\) unique.*/\1/p' "$tmp/out")
rows=$(($(wc -l < "$tmp/a.csv") - 1))
[ -n "$n" ] && [ "$rows" -eq "$n" ] && ok || bad "--csv has one row per sample ($rows rows, $n samples)"
head -1 "$tmp/a.csv" | grep -q '^host_ns,ticks,seq,acc_x' && ok || bad "--csv header"

"$build/hmd-synth" --seed 5 --profile look-around --seconds 4 -o "$tmp/p.pcap" >/dev/null
"$build/hmd-replay" --predict 20 --csv "$tmp/p.csv" "$tmp/p.pcap" > "$tmp/out" 2>&1 && ok || bad "--predict ran"
head -1 "$tmp/p.csv" | grep -q '^t_ns,ticks,qw,qx,qy,qz,pw,px,py,pz,wx,wy,wz,flags,ppx,ppy,ppz$' && ok || bad "--predict --csv header"
n=$(sed -n 's/^samples *\([0-9]*\) unique.*/\1/p' "$tmp/out")
rows=$(($(wc -l < "$tmp/p.csv") - 1))
[ "$rows" -eq "$n" ] && ok || bad "--predict --csv has one row per sample ($rows, $n)"
grep -q '^predict *20 ms, fusion eskf, predictor adaptive' "$tmp/out" && ok || bad "--predict summary"
"$build/hmd-replay" --timing "$tmp/p.pcap" > "$tmp/out" 2>&1 && ok || bad "--timing ran"
grep -q 'truth: vblank counter exact' "$tmp/out" && ok || bad "--timing checks the counter against the truth ($(grep truth "$tmp/out"))"
"$build/hmd-replay" --predict 20 --fusion nonsense "$tmp/p.pcap" >/dev/null 2>&1; [ $? -eq 2 ] && ok || bad "bad --fusion: exit 2"

"$build/hmd-synth" --seed 3 --profile still --seconds 3 --light -o "$tmp/l.pcap" >/dev/null
"$build/hmd-replay" --light-poses "$tmp/l.csv" --poses "$tmp/f.csv" "$tmp/l.pcap" > "$tmp/out" 2>&1 && ok || bad "--light-poses ran"
head -1 "$tmp/l.csv" | grep -q '^t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,residual$' && ok || bad "--light-poses header"
n=$(sed -n 's/^poses *\([0-9]*\),.*/\1/p' "$tmp/out")
rows=$(($(wc -l < "$tmp/l.csv") - 1))
[ -n "$n" ] && [ "$rows" -eq "$n" ] && [ "$rows" -gt 200 ] && ok || bad "--light-poses has one row per pose ($rows rows, $n poses)"
head -1 "$tmp/f.csv" | grep -q '^t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,sigma$' && ok || bad "--poses (fused) header"
n=$(sed -n 's/^pose 6-DoF *\([0-9]*\) fused.*/\1/p' "$tmp/out")
rows=$(($(wc -l < "$tmp/f.csv") - 1))
[ -n "$n" ] && [ "$rows" -eq "$n" ] && [ "$rows" -gt 1000 ] && ok || bad "--poses has one fused row per sample once tracked ($rows rows, $n in the summary)"
[ "$(grep -c '^  station  slot [01]: .*, at \[' "$tmp/out")" -eq 2 ] && ok || bad "summary lists both stations placed"
# tools/pose_truth.py scores those poses against the synthetic truth (python3 with
# numpy and scipy; skipped with a note without them).
if python3 -c 'import numpy, scipy' 2>/dev/null; then
    pt=$(dirname "$0")/../tools/pose_truth.py
    out=$(python3 "$pt" "$tmp/l.pcap.truth.csv" "$tmp/f.csv" --skip 1 --tracked-only 2>&1)
    rms=$(printf '%s' "$out" | sed -n 's/.*position mm RMS \([0-9.]*\) .*/\1/p')
    [ -n "$rms" ] && awk "BEGIN{exit !($rms < 1.0)}" && ok || bad "pose_truth.py scores the still fused poses under 1 mm RMS ($out)"
    python3 "$pt" "$tmp/l.pcap.truth.csv" "$tmp/p.csv" >/dev/null 2>&1; [ $? -ne 0 ] && ok ||
        bad "pose_truth.py refuses a --predict CSV without --horizon-ms"
else
    echo "tools-check: pose_truth.py not checked: python3 numpy/scipy missing"
fi

"$build/hmd-synth" --seed 4 --profile still --seconds 1 -o "$tmp/rt.pcap" >/dev/null
t0=$(date +%s%N); "$build/hmd-replay" --realtime "$tmp/rt.pcap" >/dev/null; t1=$(date +%s%N)
ms=$(( (t1 - t0) / 1000000 ))
# The capture spans ~1.15 s (config at 0.1 s, IMU from 0.15 s to 1.15 s).
[ "$ms" -ge 950 ] && ok || bad "--realtime paces the replay (took $ms ms)"

"$build/hmd-replay" >/dev/null 2>&1; [ $? -eq 2 ] && ok || bad "no capture: exit 2"
"$build/hmd-replay" --device nonsense "$tmp/a.pcap" >/dev/null 2>&1; [ $? -eq 2 ] && ok || bad "bad --device: exit 2"
"$build/hmd-replay" "$tmp/missing.pcap" > "$tmp/err" 2>&1; rc=$?
[ $rc -eq 1 ] && grep -q 'missing.pcap' "$tmp/err" && ok || bad "missing file: exit 1 naming it"
"$build/hmd-replay" --device 1:99 "$tmp/a.pcap" > "$tmp/err" 2>&1; rc=$?
[ $rc -eq 1 ] && ok || bad "absent --device: exit 1 ($(cat "$tmp/err"))"
"$build/hmd-synth" --profile nonsense -o "$tmp/x.pcap" >/dev/null 2>&1; [ $? -eq 2 ] && ok || bad "hmd-synth bad profile: exit 2"
"$build/hmd-bench" nonsense --out "$tmp/nb" > "$tmp/err" 2>&1; rc=$?
[ $rc -eq 2 ] && grep -q "unknown area 'nonsense'" "$tmp/err" && [ ! -e "$tmp/nb" ] && ok ||
    bad "hmd-bench unknown area: exit 2 before making --out ($rc: $(head -1 "$tmp/err"))"
abs_build=$(cd "$build" && pwd)
(cd "$tmp" && "$abs_build/hmd-bench" timing --quick --out deep/er/bench >/dev/null 2>&1) &&
    [ -s "$tmp/deep/er/bench/timing_clock.csv" ] && ok || bad "hmd-bench makes a nested --out"

# Bad input the tools must not summarise as if it worked (issue 16).
eye='{"distortion": {"type": "DISTORT_DPOLY3", "center_x": 0.08, "center_y": -0.006, "coeffs": [-0.225, -0.027, -0.041]}, "distortion_red": {"type": "DISTORT_DPOLY3", "center_x": 0.08, "center_y": -0.006, "coeffs": [-0.19, -0.078, -0.014]}, "distortion_blue": {"type": "DISTORT_DPOLY3", "center_x": 0.08, "center_y": -0.006, "coeffs": [-0.267, 0.039, -0.079]}, "grow_for_undistort": 0.6, "undistort_r2_cutoff": 1.137, "intrinsics": [[FOCAL, 0, -0.0888], [0, 1.0917, -0.0052], [0, 0, -1]]}'
rec_config() { # focal length of the intrinsics
    e=$(printf '%s' "$eye" | sed "s/FOCAL/$1/")
    printf '0.100 HMD CONFIG {"model_number": "Vive MV", "device_class": "hmd", "acc_bias": [0.1, -0.2, 0.3], "gyro_bias": [0.01, -0.02, 0.03], "device": {"eye_target_width_in_pixels": 1080, "eye_target_height_in_pixels": 1200}, "tracking_to_eye_transform": [%s, %s]}\n' "$e" "$e"
}
rec_config 1.2135 > "$tmp/nan.rec"
for k in 1 2 3 4 5 6; do printf '0.2%02d HMD i 3 %d 0 nan 0 1 2 3 0 0 0 %d\n' "$k" $((1000000 + 48000 * k)) "$k"; done >> "$tmp/nan.rec"
"$build/hmd-replay" "$tmp/nan.rec" > "$tmp/out" 2> "$tmp/err"; rc=$?
[ $rc -eq 1 ] && grep -q "no IMU sample in the capture (0 reports, 6 bad; last: .*'nan'" "$tmp/err" && ok ||
    bad "a capture with no sample: exit 1 with the reason ($rc: $(cat "$tmp/err"))"
mkdir "$tmp/adir"
"$build/hmd-replay" "$tmp/adir" > "$tmp/err" 2>&1; rc=$?
[ $rc -eq 1 ] && grep -q 'adir: is a directory' "$tmp/err" && ok || bad "a directory: exit 1 saying so ($(cat "$tmp/err"))"
rec_config 1.2135 > "$tmp/gap.rec"
for k in 1 2 3; do printf '0.2%02d HMD i 3 %d 0 -8192 0 1 2 3 0 0 0 %d\n' "$k" $((1000000 + 48000 * k)) "$k"; done >> "$tmp/gap.rec"
for k in 4 5 6; do printf '1000000000.2%02d HMD i 3 %d 0 -8192 0 1 2 3 0 0 0 %d\n' "$k" $((1000000 + 48000 * k)) "$k"; done >> "$tmp/gap.rec"
timeout 60 "$build/hmd-replay" --realtime "$tmp/gap.rec" > "$tmp/out" 2>&1; rc=$?
[ $rc -eq 0 ] && grep -q '^paced gaps *1 skipped' "$tmp/out" && ok || bad "--realtime skips a 1e9 s gap with a note ($rc)"
if [ -x "$build/hmd-composite" ]; then
    rec_config 1e-308 > "$tmp/lens.rec"
    printf '0.201 HMD i 3 1000000 0 -8192 0 1 2 3 0 0 0 1\n' >> "$tmp/lens.rec"
    "$build/hmd-composite" "$tmp/lens.rec" -o "$tmp/lens.png" > "$tmp/err" 2>&1; rc=$?
    [ $rc -ne 0 ] && [ ! -e "$tmp/lens.png" ] && grep -q "intrinsics\[0\]' is 1e-308, outside" "$tmp/err" && ok ||
        bad "hmd-composite refuses a 1e-308 focal length ($rc: $(head -2 "$tmp/err"))"
fi

# tools/broad_to_rec.py (BROAD trial -> Index recording): bad input is refused
# with exit 2 naming the file and the fault, nothing written; a small synthetic
# trial converts and replays. Skipped without python3 numpy + scipy.
b2r=$(dirname "$0")/../tools/broad_to_rec.py
if python3 -c 'import numpy, scipy.io' 2>/dev/null; then
    mkdir "$tmp/b2r"
    printf 'not hdf5\n' > "$tmp/junk.hdf5"
    python3 "$b2r" --out "$tmp/b2r" "$tmp/junk.hdf5" > "$tmp/out" 2> "$tmp/err"; rc=$?
    [ $rc -eq 2 ] && grep -q "junk.hdf5: \(not a readable HDF5 file\|reading .hdf5 needs h5py\)" "$tmp/err" &&
        [ -z "$(ls "$tmp/b2r")" ] && ok || bad "broad_to_rec refuses a non-HDF5 file ($rc: $(cat "$tmp/err"))"
    python3 "$b2r" --out "$tmp/b2r" "$tmp/a.csv" > "$tmp/out" 2> "$tmp/err"; rc=$?
    [ $rc -eq 2 ] && grep -q "a.csv: expected BROAD's .hdf5 or .mat" "$tmp/err" && ok ||
        bad "broad_to_rec refuses a .csv ($rc: $(cat "$tmp/err"))"
    # A trial of 100 samples at rest, tilted (acc of 1000, -2000, 8000 counts at
    # +-4 g); sample 50 spins about z past 500 deg/s.
    mk_trial() { python3 - "$@" <<'PY'
import sys, numpy as np, scipy.io
n = 100
acc = np.tile([1000.0, -2000.0, 8000.0], (n, 1)) * (4 * 9.80665 / 32768); gyr = np.zeros((n, 3)); gyr[50, 2] = 10.0
q = np.tile([1.0, 0, 0, 0], (n, 1)); q[:5] = np.nan
d = dict(imu_acc=acc, imu_gyr=gyr, opt_quat=q, movement=np.ones(n, np.uint8),
         sampling_rate=float(sys.argv[2]))
for k in sys.argv[3:]:
    del d[k]
scipy.io.savemat(sys.argv[1], d)
PY
    }
    mk_trial "$tmp/nomove.mat" 285.7142857142857 movement
    python3 "$b2r" --out "$tmp/b2r" "$tmp/nomove.mat" > "$tmp/out" 2> "$tmp/err"; rc=$?
    [ $rc -eq 2 ] && grep -q "nomove.mat: not a BROAD trial: no variable movement" "$tmp/err" &&
        [ -z "$(ls "$tmp/b2r")" ] && ok || bad "broad_to_rec refuses a trial without movement ($rc: $(cat "$tmp/err"))"
    mk_trial "$tmp/rate.mat" 290
    python3 "$b2r" --out "$tmp/b2r" "$tmp/rate.mat" > "$tmp/out" 2> "$tmp/err"; rc=$?
    [ $rc -eq 2 ] && grep -q "rate.mat: sampling_rate 290.0 Hz is not 48 MHz / an integer" "$tmp/err" && ok ||
        bad "broad_to_rec refuses a rate off the 48 MHz clock ($rc: $(cat "$tmp/err"))"
    cfg=${CAPTURES:-$(dirname "$0")/../../shared/captures}/index-yank-up-down.rec.gz
    if [ -r "$cfg" ]; then
        mk_trial "$tmp/t.mat" 285.7142857142857
        python3 "$b2r" --config "$cfg" --out "$tmp/b2r" "$tmp/t.mat" > "$tmp/out" 2> "$tmp/err" && ok ||
            bad "broad_to_rec converts a synthetic trial ($(cat "$tmp/err"))"
        [ "$(zcat "$tmp/b2r/t.truth.csv.gz" | wc -l)" -eq 96 ] && ok || bad "truth: a header and the 95 samples with optical truth"
        zcat "$tmp/b2r/t.rec.gz" | awk '$3 == "i" && $NF == 50 { exit !($11 == -32768) }' && ok ||
            bad "the spin past 500 deg/s is clipped to -32768 raw counts"
        "$build/hmd-replay" "$tmp/b2r/t.rec.gz" > "$tmp/out" 2>&1
        grep -q '^samples *100 unique' "$tmp/out" && grep -q '^saturated *1 samples' "$tmp/out" &&
            grep -q '^gravity *mean acc \[1.19710, -2.39420, 9.57681\]' "$tmp/out" && ok ||
            bad "the converted trial replays: 100 samples, 1 clipped, the headset frame is BROAD's ($(grep -E '^(samples|saturated|gravity)' "$tmp/out"))"
        "$build/hmd-bench" predict --quick --broad "$tmp/b2r" --out "$tmp/bb" > "$tmp/out" 2>&1
        [ "$(grep -c '^eskf,t,' "$tmp/bb/broad.csv")" -eq 1 ] && ok ||
            bad "hmd-bench --broad DIR scores a folder of converted trials ($(grep BROAD "$tmp/out" | head -2))"
    else
        echo "tools-check: broad_to_rec's conversion not checked: $cfg absent"
    fi
else
    echo "tools-check: broad_to_rec.py not checked: python3 numpy/scipy missing"
fi

echo "tools-check: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
