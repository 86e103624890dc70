#!/bin/sh
# Replay speed against decompression, side by side in one run: decoding a
# capture must not cost more than 2x what `zcat` of the same file costs.
# Usage: tools/bench-replay.sh BUILD CAPTURES   (writes BUILD/bench/replay.csv)
set -eu
build=$1; captures=$2
cap="$captures/vive_cal.pcap.gz"
if [ ! -f "$cap" ]; then
    echo "bench-replay: $cap not found: skipping (set CAPTURES=DIR)"; exit 0
fi
mkdir -p "$build/bench"
out="$build/bench/replay.csv"
echo "run,zcat_s,replay_s,ratio" > "$out"
now() { date +%s.%N; }
for i in 1 2 3 4 5; do
    t0=$(now); zcat "$cap" > /dev/null; t1=$(now)
    "$build/hmd-replay" "$cap" > /dev/null; t2=$(now)
    awk -v i="$i" -v a="$t0" -v b="$t1" -v c="$t2" \
        'BEGIN { printf "%d,%.4f,%.4f,%.3f\n", i, b - a, c - b, (c - b) / (b - a) }' >> "$out"
done
awk -F, 'NR > 1 { if (z == "" || $2 < z) z = $2; if (r == "" || $3 < r) r = $3 }
    END { printf "replay speed (best of 5): zcat %.3f s, hmd-replay %.3f s, ratio %.2f (target <= 2)\n", z, r, r / z }' "$out"
echo "per-run times in $out"
