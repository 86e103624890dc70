#!/bin/sh
# make check: Debian's hello_xr on the built runtime, headless on lavapipe,
# with Khronos' core validation layer, for each Vulkan graphics plugin.
# Checks: exit 0, no validation messages (OpenXR core validation, and the
# Vulkan validation layer hello_xr loads on its device), at least MIN_FRAMES
# frames composited (the runtime's HMD_XR_STATS file), and a last composited
# frame (HMD_XR_DUMP_PNG) that is not blank. A synthesised walk with light
# (HMD_CAPTURE) must show the head moving. Then openxr_runtime_list.
# Usage: tests/openxr/hello_xr.sh BUILD [SECONDS] [MIN_FRAMES]
set -u
build=$1; secs=${2:-${HMD_XR_CHECK_SECONDS:-8}}; min=${3:-${HMD_XR_CHECK_MIN_FRAMES:-8}}
json=$build/openxr_hmd.json
out=$build/openxr-check
mkdir -p "$out"
for tool in hello_xr openxr_runtime_list; do
    if ! command -v $tool >/dev/null 2>&1; then
        echo "openxr check: $tool not installed (Debian: libopenxr-utils); skipped"
        exit 0
    fi
done
if ! ls /usr/share/openxr/1/api_layers/explicit.d/*core_validation* >/dev/null 2>&1; then
    echo "openxr check: the core validation layer is not installed (openxr-layer-corevalidation)" >&2
    exit 1
fi
fail=0
for g in Vulkan2 Vulkan; do
    log=$out/hello_xr-$g.log; stats=$out/stats-$g.txt; png=$out/last-frame-$g.png
    rm -f "$log" "$stats" "$png"
    # The stdin pipe closes after $secs: hello_xr's "press any key" thread ends the run.
    cmd="XR_RUNTIME_JSON=$json XR_ENABLE_API_LAYERS=XR_APILAYER_LUNARG_core_validation HMD_XR_STATS=$stats HMD_XR_DUMP_PNG=$png hello_xr -g $g -ff Hmd -vc Stereo"
    echo "openxr check: (sleep $secs) | $cmd"
    (sleep "$secs") | env XR_RUNTIME_JSON="$json" XR_ENABLE_API_LAYERS=XR_APILAYER_LUNARG_core_validation \
        HMD_XR_STATS="$stats" HMD_XR_DUMP_PNG="$png" timeout $((secs + 60)) \
        hello_xr -g $g -ff Hmd -vc Stereo >"$log" 2>&1
    rc=$?
    bad=""
    [ "$rc" -eq 0 ] || bad="$bad exit $rc;"
    # Validation output: core validation's VUIDs and its error/warning
    # records, the Vulkan layer's "Validation Error"/"Validation Warning".
    nval=$(grep -c -E 'VUID-|VALIDATION LAYER ERROR|Validation (Error|Warning)' "$log")
    [ "$nval" -eq 0 ] || bad="$bad $nval validation messages;"
    frames=$(sed -n 's/^frames_composited=//p' "$stats" 2>/dev/null)
    submitted=$(sed -n 's/^frames_submitted=//p' "$stats" 2>/dev/null)
    lit=$(sed -n 's/^lit_share=//p' "$stats" 2>/dev/null)
    [ "${frames:-0}" -ge "$min" ] || bad="$bad ${frames:-0} frames composited (want >= $min);"
    [ -s "$png" ] || bad="$bad no $png;"
    if ! awk -v l="${lit:--1}" 'BEGIN { exit !(l >= 0.05) }'; then bad="$bad last frame blank (lit share ${lit:-none});"; fi
    summary=$(grep -o 'libhmd openxr: [0-9]* frames submitted.*skipped' "$log" | tail -1)
    if [ -n "$bad" ]; then
        echo "openxr check: hello_xr -g $g FAILED:$bad (log $log)"
        tail -20 "$log"
        fail=1
    else
        echo "openxr check: hello_xr -g $g ok: $submitted submitted, $frames composited, lit share $lit, 0 validation messages"
        echo "  ${summary#libhmd openxr: }"
    fi
done
# 6-DoF: a synthesised walk with two base stations (HMD_CAPTURE): the head
# must move in LOCAL once the light has made a world.
walk=$out/walk.pcap; stats=$out/stats-walk.txt; log=$out/hello_xr-walk.log
if "$build/hmd-synth" --seed 2 --profile walk --seconds 30 --light -o "$walk" >/dev/null 2>&1; then
    rm -f "$stats"
    (sleep "$secs") | env XR_RUNTIME_JSON="$json" HMD_CAPTURE="$walk" HMD_XR_STATS="$stats" timeout $((secs + 60)) \
        hello_xr -g Vulkan2 -ff Hmd -vc Stereo >"$log" 2>&1
    gen=$(sed -n 's/^world_generation=//p' "$stats" 2>/dev/null)
    travel=$(sed -n 's/^head_travel_m=//p' "$stats" 2>/dev/null)
    if [ "${gen:-0}" -ge 1 ] && echo "${travel:-0,0,0}" | awk -F, '{ exit !($1 + $3 >= 0.1) }'; then
        echo "openxr check: hello_xr on a synthesised walk: world generation $gen, head travel (x,y,z) $travel m"
    else
        echo "openxr check: hello_xr on a synthesised walk FAILED: world generation ${gen:-none}, head travel ${travel:-none} (log $log)"
        fail=1
    fi
else
    echo "openxr check: hmd-synth could not write $walk"; fail=1
fi
list=$out/runtime_list.txt
XR_RUNTIME_JSON="$json" timeout 60 openxr_runtime_list >"$list" 2>&1
if grep -q "libhmd" "$list" && grep -q "XR_KHR_vulkan_enable2" "$list"; then
    echo "openxr check: openxr_runtime_list lists libhmd and its extensions"
else
    echo "openxr check: openxr_runtime_list does not list the runtime:"; cat "$list"; fail=1
fi
exit $fail
