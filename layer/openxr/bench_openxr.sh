#!/bin/sh
# make bench: hello_xr on the runtime for a fixed number of frames (the
# runtime asks it to exit after HMD_XR_EXIT_AFTER_FRAMES), once per
# distortion pipeline (HMD_XR_COMPOSITOR=per-pixel, =mesh) and once with
# =copy (the runtime without the distortion pass). Prints frames/s submitted
# and composited, the runtime's CPU share, frame-time p50/p99 and xrWaitFrame
# wake lateness; writes OUT/openxr.csv (OUT: default BUILD/bench).
# Usage: layer/openxr/bench_openxr.sh BUILD [FRAMES] [OUT]
set -u
build=$1; frames=${2:-${HMD_XR_BENCH_FRAMES:-60}}; out=${3:-$build/bench}
command -v hello_xr >/dev/null 2>&1 || { echo "bench openxr: hello_xr not installed; skipped"; exit 0; }
mkdir -p "$out"
csv=$out/openxr.csv
echo "mode,frames_submitted,frames_composited,seconds,submitted_per_s,composited_per_s,frame_p50_ms,frame_p99_ms,readback_ms,composite_ms,runtime_cpu_share,wait_late_p50_ms,wait_late_p99_ms,wait_late_max_ms,vblanks_skipped" > "$csv"
for mode in per-pixel mesh copy; do
    stats=$out/openxr-$mode.txt
    rm -f "$stats"
    # stdin stays open (a fifo held by sleep) so only the runtime's exit
    # request ends the run; the sleep is ended after.
    fifo=$out/openxr-stdin.fifo
    rm -f "$fifo"; mkfifo "$fifo"
    sleep 600 >"$fifo" &
    holder=$!
    env XR_RUNTIME_JSON="$build/openxr_hmd.json" HMD_XR_STATS="$stats" \
        HMD_XR_EXIT_AFTER_FRAMES="$frames" HMD_XR_COMPOSITOR="$mode" \
        timeout 600 hello_xr -g Vulkan2 -ff Hmd -vc Stereo <"$fifo" >"$out/openxr-$mode.log" 2>&1
    rc=$?
    kill "$holder" 2>/dev/null; wait "$holder" 2>/dev/null; rm -f "$fifo"
    get() { sed -n "s/^$1=//p" "$stats"; }
    if [ ! -s "$stats" ]; then echo "bench openxr ($mode): no stats (hello_xr exit $rc)"; continue; fi
    printf '%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s\n' $mode "$(get frames_submitted)" "$(get frames_composited)" \
        "$(get seconds)" "$(get submitted_per_s)" "$(get composited_per_s)" "$(get frame_p50_ms)" "$(get frame_p99_ms)" \
        "$(get readback_ms)" "$(get composite_ms)" "$(get runtime_cpu_share)" "$(get wait_late_p50_ms)" \
        "$(get wait_late_p99_ms)" "$(get wait_late_max_ms)" "$(get vblanks_skipped)" >> "$csv"
    echo "bench openxr ($mode, $(get compositor)): $(get frames_submitted) frames in $(get seconds) s:" \
         "$(get submitted_per_s) submitted/s, $(get composited_per_s) composited/s into the $(get panel) panel;" \
         "frame p50 $(get frame_p50_ms) ms p99 $(get frame_p99_ms) ms; runtime CPU share $(get runtime_cpu_share);" \
         "xrWaitFrame late p50 $(get wait_late_p50_ms) ms p99 $(get wait_late_p99_ms) ms; hello_xr exit $rc"
done
echo "bench openxr: $csv"
