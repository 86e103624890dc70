#!/bin/sh
# The libFuzzer runs behind `make fuzz` and `make fuzz-check` (fuzz.mk).
# Usage: tests/fuzz/fuzz.sh run SECONDS FUZZ_DIR SEEDS merge|nomerge NAME...
#        tests/fuzz/fuzz.sh check RUNS FUZZ_DIR SEEDS NAME...
# run: each harness for SECONDS from its committed corpus (tests/fuzz/corpus/
# NAME), the seeds in SEEDS/NAME and its regressions; prints execs, execs/s
# (and per CPU second), coverage (cov: edges, ft: features) and crashes, and with `merge` folds
# what it found into tests/fuzz/corpus/NAME: the smallest set of committed
# and new inputs (-set_cover_merge, edges only) that covers what the seeds
# do not, so the committed corpus holds only what make-corpus.sh cannot
# rebuild, within FUZZ_CORPUS_KB (96) per harness. Crashing inputs land in
# FUZZ_DIR/artifacts/NAME.
# check: each harness over its regressions and its committed corpus (each
# input once), then RUNS inputs mutated from those and the seeds with a fixed
# seed, in a scratch folder emptied first.
set -u
mode=$1; amount=$2; dir=$3; seeds=$4; shift 4
merge=nomerge
[ "$mode" = run ] && { merge=$1; shift; }
# ASan's default 256 MB quarantine hands every allocation fresh pages, and
# the page faults cost more than the harness (fuzz_pcap 985 -> 3894 execs/s
# in two 15 s runs). A use-after-free inside one input (a few MB) is still
# caught.
export ASAN_OPTIONS="${ASAN_OPTIONS:-quarantine_size_mb=16}"
opts="-print_final_stats=1 -rss_limit_mb=2048 -timeout=25"
# What each committed corpus may hold (the repository carries it).
budget_kb=${FUZZ_CORPUS_KB:-96}
# Inputs are capped so a harness keeps 2000 execs/s: a capture costs about
# 25 us per KB under the sanitizers (fuzz_api at 16 KB: 769 execs/s, at 8 KB
# 1909). 8 KB still holds the synthetic config read (5 KB) and some 80
# samples after it.
max_len() {
    case $1 in
        fuzz_pcap | fuzz_rec | fuzz_api) echo 8192 ;;
        *) echo 0 ;;
    esac
}
files_in() { find "$1" -type f ! -name '.*' 2>/dev/null | sort; }
# shellcheck disable=SC2046
kb_of() { cat /dev/null $(files_in "$1") | wc -c | awk '{ print int(($1 + 1023) / 1024) }'; }
fail=0
for n in "$@"; do
    bin=$dir/$n
    art=$dir/artifacts/$n
    corpus=tests/fuzz/corpus/$n
    regs=tests/fuzz/regressions/$n
    mkdir -p "$art" "$corpus" "$regs"
    ml="-max_len=$(max_len "$n")"
    [ "$ml" = "-max_len=0" ] && ml=
    if [ "$mode" = check ]; then
        log=$dir/$n.check.log
        once=$(files_in "$regs"; files_in "$corpus")
        : > "$log"
        if [ -n "$once" ]; then
            # shellcheck disable=SC2086
            "$bin" -artifact_prefix="$art/" $once >> "$log" 2>&1 || {
                tail -40 "$log"; echo "fuzz-check: $n fails on a regression or corpus input"
                exit 1; }
        fi
        scratch=$dir/check/$n
        rm -rf "$scratch"; mkdir -p "$scratch"
        # shellcheck disable=SC2086
        "$bin" $opts $ml -runs="$amount" -seed=1 -artifact_prefix="$art/" "$scratch" "$corpus" \
            "$seeds/$n" >> "$log" 2>&1 || {
            tail -40 "$log"; echo "fuzz-check: $n crashed (input in $art/)"; exit 1; }
        echo "fuzz-check: $n ok ($(echo "$once" | grep -c .) regression and corpus inputs, $amount runs)"
        continue
    fi
    work=$dir/work/$n
    log=$dir/$n.log
    rm -rf "$work"; mkdir -p "$work"
    before=$(files_in "$art" | wc -l)
    # The CPU time too: on a shared machine execs per CPU second is the
    # figure that compares (wall-clock execs/s drops with the load).
    timer=
    [ -x /usr/bin/time ] && timer="/usr/bin/time -f %U+%S -o $dir/$n.time"
    # shellcheck disable=SC2086
    $timer "$bin" $opts $ml -max_total_time="$amount" -artifact_prefix="$art/" "$work" "$corpus" \
        "$seeds/$n" "$regs" > "$log" 2>&1
    rc=$?
    cpu=$( [ -n "$timer" ] && tail -1 "$dir/$n.time" | awk -F+ '{ print $1 + $2 }')
    crashes=$(($(files_in "$art" | wc -l) - before))
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$log" | tail -1)
    if [ "$merge" = merge ] && [ "$rc" -eq 0 ]; then
        # The seeds first (their features count as known), then what to keep.
        m=$dir/merge/$n
        rm -rf "$m"; mkdir -p "$m"
        for f in $(files_in "$seeds/$n"); do cp "$f" "$m/seed-$(basename "$f")"; done
        # shellcheck disable=SC2086
        if "$bin" -set_cover_merge=1 -use_counters=0 $ml "$m" "$corpus" "$work" \
            > "$dir/$n.merge.log" 2>&1; then
            rm -f "$m"/seed-*
            rm -f "$corpus"/*
            # Within its budget: the largest inputs go first (they are the
            # slowest too, and the merge kept the smallest that cover).
            total=0
            for f in $(ls -rS "$m"); do
                sz=$(wc -c < "$m/$f")
                [ $((total + sz)) -gt $((budget_kb * 1024)) ] && continue
                total=$((total + sz))
                cp "$m/$f" "$corpus/"
            done
        else
            echo "$n: merge failed (see $dir/$n.merge.log); corpus left as it was"
        fi
    fi
    per_cpu=$(awk -v e="${execs:-0}" -v c="${cpu:-0}" 'BEGIN { if (c > 0) printf "%d", e / c; else print "?" }')
    printf '%-16s %9s execs %6s execs/s (%6s per CPU s)  %-20s crashes %s  corpus %3d files %4d KB\n' \
        "$n" "${execs:-?}" "${rate:-?}" "$per_cpu" "${cov:-cov: ? ft: ?}" "$crashes" \
        "$(files_in "$corpus" | wc -l)" "$(kb_of "$corpus")" | tee -a "$dir/summary.txt"
    if [ "$rc" -ne 0 ]; then
        grep -E '^==[0-9]+==|SUMMARY|^fuzz_|#[0-9]+ .* in ' "$log" | head -20
        echo "$n: crash; input in $art/ (fix it, then keep it in $regs/)"
        fail=1
    fi
done
exit $fail
