#!/bin/sh
# make bench: Debian's hello_xr on the runtime for a fixed number of frames
# (the runtime asks it to exit after HMD_XR_EXIT_AFTER_FRAMES), with the
# distortion pass (HMD_XR_COMPOSITOR=per-pixel, lavapipe's default) and with
# the copy (=copy: the runtime without the distortion pass), at the default
# render scale and at the one that gives the pixel count of Monado's
# 896x1007 eyes (HMD_XR_RENDER_SCALE=0.5215: 901x1001 on a Vive). The
# distortion pass runs twice: sampling the app's images (the shared path,
# the default) and with HMD_XR_SHARE=0 (the read-back copy). The runs
# alternate per scale, so they share the VM's phase as closely as separate
# processes can; the ratio to the copy is per scale.
# Prints and writes OUT/openxr.csv (OUT: default BUILD/bench): app frames/s,
# composited/s, frames dropped, xrEndFrame p50/p99, the app's and the
# compositor's CPU (cores: all threads, lavapipe's included), composite ms.
# Usage: layer/openxr/bench_openxr.sh BUILD [FRAMES] [OUT]
set -u
build=$1; frames=${2:-${HMD_XR_BENCH_FRAMES:-300}}; out=${3:-$build/bench}
command -v hello_xr >/dev/null 2>&1 || { echo "bench openxr: hello_xr not installed; skipped"; exit 0; }
mkdir -p "$out"
csv=$out/openxr.csv
keys="frames_submitted frames_composited frames_dropped frames_shared seconds submitted_per_s composited_per_s endframe_p50_ms endframe_p99_ms app_cpu_share compositor_cpu_share composite_ms frame_p50_ms frame_p99_ms wait_late_p99_ms"
echo "mode,render_scale,eye,$(echo $keys | tr ' ' ',')" > "$csv"
echo "bench openxr: $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg) (shared: other work on the machine shows in every number)"
printf '%-18s %-6s %-9s %8s %8s %7s %8s %8s %6s %6s %8s\n' mode scale eye "app f/s" "comp/s" dropped "end p50" "end p99" "CPU app" "comp" "comp ms"
for scale in 1 0.5215; do
    copy_fps=""
    for run in copy per-pixel per-pixel-readback; do
        mode=${run%-readback}; share=1; [ "$run" = "$mode" ] || share=0
        stats=$out/openxr-$run-$scale.txt
        rm -f "$stats"
        # stdin stays open (a fifo held by sleep) so only the runtime's exit
        # request ends the run; the sleep is ended after.
        fifo=$out/openxr-stdin.fifo
        rm -f "$fifo"; mkfifo "$fifo"
        sleep 600 >"$fifo" &
        holder=$!
        env XR_RUNTIME_JSON="$build/openxr_hmd.json" HMD_XR_STATS="$stats" HMD_XR_RENDER_SCALE="$scale" \
            HMD_XR_EXIT_AFTER_FRAMES="$frames" HMD_XR_COMPOSITOR="$mode" HMD_XR_SHARE=$share \
            timeout 600 hello_xr -g Vulkan2 -ff Hmd -vc Stereo <"$fifo" >"$out/openxr-$run-$scale.log" 2>&1
        rc=$?
        kill "$holder" 2>/dev/null; wait "$holder" 2>/dev/null; rm -f "$fifo"
        get() { sed -n "s/^$1=//p" "$stats"; }
        if [ ! -s "$stats" ]; then echo "bench openxr ($run, scale $scale): no stats (hello_xr exit $rc)"; continue; fi
        row="$run,$scale,$(get eye)"
        for k in $keys; do row="$row,$(get $k)"; done
        echo "$row" >> "$csv"
        printf '%-18s %-6s %-9s %8s %8s %7s %8s %8s %6s %6s %8s\n' $run $scale "$(get eye)" "$(get submitted_per_s)" \
            "$(get composited_per_s)" "$(get frames_dropped)" "$(get endframe_p50_ms)" "$(get endframe_p99_ms)" \
            "$(get app_cpu_share)" "$(get compositor_cpu_share)" "$(get composite_ms)"
        fps=$(get submitted_per_s)
        if [ "$run" = copy ]; then copy_fps=$fps
        elif [ -n "$copy_fps" ]; then
            awk -v d="$fps" -v c="$copy_fps" -v s="$scale" -v r="$run" \
                'BEGIN { if (c > 0) printf "bench openxr: scale %s: %s at %.0f%% of the copy'"'"'s app frame rate\n", s, r, 100 * d / c }'
        fi
    done
done
if command -v gnuplot >/dev/null 2>&1 && [ -f tools/charts/openxr.gp ]; then
    gnuplot -e "dir='$out'" tools/charts/openxr.gp && echo "bench openxr: $out/openxr.png"
fi
echo "bench openxr: $csv"
