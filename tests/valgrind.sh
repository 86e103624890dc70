#!/bin/sh
# valgrind memcheck over hmd-replay: a synthesised capture and, when the
# folder exists, every real capture; then the error paths (a capture cut
# mid-record, one cut inside its config read, a gzip cut short, the fuzz
# regression inputs), where hmd-replay fails on purpose and only memcheck's
# verdict counts. Any memcheck error or leak (definite, indirect or
# possible) fails the run; the logs stay in BUILD/valgrind.
# Usage: tests/valgrind.sh BUILD [CAPTURES]
set -u
build=$1; captures=${2:-}
command -v valgrind >/dev/null 2>&1 || { echo "valgrind.sh: valgrind is not installed (apt-get install -y valgrind)" >&2; exit 1; }
[ -x "$build/hmd-replay" ] && [ -x "$build/hmd-synth" ] || { echo "valgrind.sh: build $build first" >&2; exit 1; }
out=$build/valgrind
rm -rf "$out"
mkdir -p "$out/in"
# With two Lighthouse 1.0 stations: the light path (decoder, OOTX, tracker,
# solver, track6) runs under memcheck too, not only the real LH2 capture's.
"$build/hmd-synth" --seed 3 --profile fast-turn --seconds 6 --no-truth --light -o "$out/synth.pcap" >/dev/null || exit 1
set -- "$out/synth.pcap"
if [ -n "$captures" ] && [ -d "$captures" ]; then
    for f in "$captures"/*.pcap "$captures"/*.pcap.gz "$captures"/*.pcapng "$captures"/*.pcapng.gz \
             "$captures"/*.rec "$captures"/*.rec.gz; do
        [ -f "$f" ] && set -- "$@" "$f"
    done
fi
# Broken on purpose (hmd-replay's own exit status is not checked for these).
head -c 30000 "$out/synth.pcap" > "$out/in/broken-cut-mid-record.pcap"
head -c 2000 "$out/synth.pcap" > "$out/in/broken-cut-in-config.pcap"
gzip -9nc "$out/synth.pcap" | head -c 20000 > "$out/in/broken-cut.pcap.gz"
for f in tests/fuzz/regressions/fuzz_pcap/* tests/fuzz/regressions/fuzz_rec/*; do
    [ -f "$f" ] && cp "$f" "$out/in/broken-regression-$(basename "$f")"
done
set -- "$@" "$out"/in/broken-*
fail=0
for cap in "$@"; do
    name=$(basename "$cap")
    log=$out/$name.log
    start=$(date +%s)
    valgrind --tool=memcheck --leak-check=full --show-leak-kinds=all \
        --errors-for-leak-kinds=definite,indirect,possible --error-exitcode=99 \
        --track-origins=yes --log-file="$log" "$build/hmd-replay" "$cap" >"$out/$name.out" 2>&1
    rc=$?
    errs=$(sed -n 's/.*ERROR SUMMARY: \([0-9]*\) errors.*/\1/p' "$log" | tail -1)
    lost=$(grep -E "definitely lost:|indirectly lost:|possibly lost:" "$log" | sed 's/^==[0-9]*== *//' | tr -s ' ' | paste -sd';' -)
    printf 'valgrind: %-32s rc %-3s errors %-3s %ss  %s\n' "$name" "$rc" "${errs:-?}" \
        $(( $(date +%s) - start )) "${lost:-no leaks}"
    case "$name" in
        broken-*) [ "$rc" -eq 99 ] && fail=1 ;;
        *) if [ "$rc" -ne 0 ]; then
               fail=1
               [ "$rc" -eq 99 ] || echo "valgrind: hmd-replay $name exited $rc (see $out/$name.out)"
           fi ;;
    esac
done
[ $fail -eq 0 ] && echo "valgrind: clean" || echo "valgrind: errors, see $out/*.log"
exit $fail
