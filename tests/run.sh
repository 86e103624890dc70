#!/bin/sh
# Runs each cmocka test binary and adds up what they report.
# Usage: tests/run.sh BUILD CAPTURES TEST...
# Tests that need the real captures read them from $HMD_CAPTURES and skip
# with a message when that folder is absent.
set -u
build=$1; captures=$2; shift 2
export HMD_CAPTURES="$captures"
export HMD_BUILD="$build"
passed=0; failed=0; skipped=0; broken=""
for t in "$@"; do
    out=$("$t" 2>&1); rc=$?
    printf '%s\n' "$out"
    p=$(printf '%s\n' "$out" | sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' | tail -1)
    f=$(printf '%s\n' "$out" | sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' | tail -1)
    s=$(printf '%s\n' "$out" | sed -n 's/^\[  SKIPPED \] \([0-9]*\) test.*/\1/p' | tail -1)
    passed=$((passed + ${p:-0})); failed=$((failed + ${f:-0})); skipped=$((skipped + ${s:-0}))
    if [ "$rc" -ne 0 ] && [ -z "$f" ]; then failed=$((failed + 1)); broken="$broken $t"; fi
done
[ -n "$broken" ] && echo "crashed or exited non-zero without a cmocka summary:$broken"
echo "== $build =="
echo "tests: $passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
