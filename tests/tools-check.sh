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
head -1 "$tmp/p.csv" | grep -q '^t_ns,ticks,qw,qx,qy,qz,pw,px,py,pz,wx,wy,wz,flags$' && ok || bad "--predict --csv header"
n=$(sed -n 's/^samples *\([0-9]*\) unique.*/\1/p' "$tmp/out")
rows=$(($(wc -l < "$tmp/p.csv") - 1))
[ "$rows" -eq "$n" ] && ok || bad "--predict --csv has one row per sample ($rows, $n)"
grep -q '^predict *20 ms, fusion eskf, predictor adaptive' "$tmp/out" && ok || bad "--predict summary"
"$build/hmd-replay" --timing "$tmp/p.pcap" > "$tmp/out" 2>&1 && ok || bad "--timing ran"
grep -q 'truth: vblank counter exact' "$tmp/out" && ok || bad "--timing checks the counter against the truth ($(grep truth "$tmp/out"))"
"$build/hmd-replay" --predict 20 --fusion nonsense "$tmp/p.pcap" >/dev/null 2>&1; [ $? -eq 2 ] && ok || bad "bad --fusion: exit 2"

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

echo "tools-check: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
