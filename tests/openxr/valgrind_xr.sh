#!/bin/sh
# valgrind memcheck on hello_xr running on the runtime for a few frames
# (make valgrind). Mesa's lavapipe and LLVM, the Vulkan validation layer, the
# OpenXR loader and hello_xr itself report leaks of their own, and glibc's
# dynamic loader a known false positive (an SSE2 strncmp past a string in
# dl-load.c); none of those are ours. The check fails on any error or
# definite/indirect leak record with a frame in libhmd's own sources.
# Under memcheck the distortion pass outlasts the compositor's 30 s fence
# wait, so frames reach the runtime but are not composited: this checks the
# runtime's memory, not the pass (hmd-composite's is checked by ASan).
# Usage: tests/openxr/valgrind_xr.sh BUILD [FRAMES]
set -u
build=$1; frames=${2:-3}
command -v hello_xr >/dev/null 2>&1 || { echo "valgrind_xr: hello_xr not installed: skipped"; exit 0; }
command -v valgrind >/dev/null 2>&1 || { echo "valgrind_xr: valgrind not installed: skipped"; exit 0; }
out=$build/valgrind-xr
mkdir -p "$out"
log=$out/memcheck.log
fifo=$out/stdin.fifo
rm -f "$fifo" && mkfifo "$fifo"
# hello_xr quits on EOF: keep its stdin open until the runtime asks it to exit.
sleep 1200 > "$fifo" &
holder=$!
XR_RUNTIME_JSON=$build/openxr_hmd.json HMD_XR_EXIT_AFTER_FRAMES=$frames HMD_XR_STATS=$out/stats.txt \
    timeout 1200 valgrind --leak-check=full --show-leak-kinds=definite,indirect --num-callers=40 \
    --log-file="$log" hello_xr -g Vulkan2 -ff Hmd -vc Stereo < "$fifo" > "$out/hello_xr.out" 2>&1
rc=$?
kill "$holder" 2>/dev/null
rm -f "$fifo"
submitted=$(sed -n 's/^frames_submitted=//p' "$out/stats.txt" 2>/dev/null)
ours=$(awk 'BEGIN { RS = "==[0-9]+== \n" }
    /dl-load\.c/ { next }
    /(Invalid|uninitialised|definitely lost|indirectly lost|Mismatched|overlap)/ &&
    /\((xr|api|hmd|vive|fusion|predict|quat|neck|clock|vsync|pacer|optics|lens|hidden_area|warp|compositor|replay|transport|live|usb|synth)[a-z_]*\.c:[0-9]+\)/ { n++ }
    END { print n + 0 }' "$log")
total=$(sed -n 's/.*ERROR SUMMARY: \([0-9]*\) errors.*/\1/p' "$log" | tail -1)
echo "valgrind_xr: hello_xr exit $rc, ${submitted:-0} frames submitted; memcheck: ${total:-?} records in all (Mesa, loader, hello_xr, glibc), $ours in libhmd's code (log: $log)"
[ "$rc" -eq 0 ] && [ "$ours" -eq 0 ] && [ "${submitted:-0}" -ge 1 ]
