#!/bin/sh
# make conformance CTS=DIR: the Khronos OpenXR CTS (already built, outside the
# tree) against this build's runtime, non-interactive, in four configurations:
# XR_KHR_vulkan_enable2 and XR_KHR_vulkan_enable, each plain and with the
# invalid-handle and invalid-type checks (-H -T). Prints the totals of each
# (test cases passed/failed/skipped, assertions) and the failed test cases;
# exits 1 when a test case failed in any of them.
#
#   sh layer/openxr/conformance.sh BUILD CTS_DIR [CONFIG...]
#
# CTS_DIR is the CTS's CMake build folder (or the folder of conformance_cli
# in it). CONFIG: vulkan2 vulkan2-HT vulkan vulkan-HT (default: all four).
# Environment: CTS_COMPOSITOR (HMD_XR_COMPOSITOR for the runs; the make
# target passes "copy", which makes a run about a minute shorter), CTS_ARGS
# (more conformance_cli arguments, e.g. a test name).
set -u
BUILD=${1:?usage: conformance.sh BUILD CTS_DIR [CONFIG...]}
CTS=${2:-}
if [ $# -ge 2 ]; then shift 2; else shift $#; fi

how_to_build() {
    cat >&2 <<'EOF'
Build the CTS first, outside this tree (about 5 min on an idle 2-core machine, 30 loaded):
  fetch or clone github.com/KhronosGroup/OpenXR-CTS, check out tag openxr-cts-1.1.41.0 into SRC
  in SRC/src/conformance/conformance_test/CMakeLists.txt disable the git-lfs check
    (the if(LFS_CHECK_STRINGS MATCHES ...) block) and replace the LFS pointer
    pbr_assets/brdf_lut.png there with any valid 3- or 4-channel PNG
  sudo apt-get install libxxf86vm-dev libxcb-glx0-dev libxrandr-dev
  cmake -S SRC -B DIR -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBUILD_API_LAYERS=OFF \
        -DBUILD_TESTS=OFF -DBUILD_CONFORMANCE_TESTS=ON
  nice -n 10 ninja -C DIR -j2 conformance_cli
then: make conformance CTS=DIR
EOF
}

if [ -z "$CTS" ]; then
    echo "conformance: no CTS given: make conformance CTS=DIR" >&2
    how_to_build
    exit 2
fi
CLI_DIR=
for d in "$CTS" "$CTS/src/conformance/conformance_cli"; do
    if [ -x "$d/conformance_cli" ]; then CLI_DIR=$(cd "$d" && pwd); break; fi
done
if [ -z "$CLI_DIR" ]; then
    echo "conformance: no conformance_cli in $CTS or $CTS/src/conformance/conformance_cli" >&2
    how_to_build
    exit 2
fi
JSON=$(cd "$BUILD" && pwd)/openxr_hmd.json
[ -f "$JSON" ] || { echo "conformance: $JSON missing: run make first" >&2; exit 2; }
OUT=$(cd "$BUILD" && pwd)/conformance
mkdir -p "$OUT"
[ $# -gt 0 ] || set -- vulkan2 vulkan2-HT vulkan vulkan-HT

status=0
for cfg in "$@"; do
    case $cfg in
    vulkan2) args="-G vulkan2" ;;
    vulkan2-HT) args="-G vulkan2 -H -T" ;;
    vulkan) args="-G vulkan" ;;
    vulkan-HT) args="-G vulkan -H -T" ;;
    *) echo "conformance: unknown configuration $cfg (vulkan2 vulkan2-HT vulkan vulkan-HT)" >&2; exit 2 ;;
    esac
    log=$OUT/$cfg.log
    xml=$OUT/$cfg.xml
    rm -f "$xml"
    # shellcheck disable=SC2086 # args and CTS_ARGS are word lists
    (cd "$CLI_DIR" && env XR_RUNTIME_JSON="$JSON" HMD_XR_QUIET=1 ${CTS_COMPOSITOR:+HMD_XR_COMPOSITOR=$CTS_COMPOSITOR} \
        ./conformance_cli "exclude:[interactive]" $args --apiVersion 1.0 ${CTS_ARGS:-} \
        --reporter console::out=- --reporter "junit::out=$xml") > "$log" 2>&1
    rc=$?
    echo "== $cfg: conformance_cli \"exclude:[interactive]\" $args --apiVersion 1.0${CTS_ARGS:+ $CTS_ARGS} (exit $rc; $log, $xml)"
    python3 - "$log" "$xml" <<'EOF' || status=1
import re, sys
import xml.etree.ElementTree as ET
log = open(sys.argv[1], errors="replace").read()
def totals(word):
    m = re.findall(r"^%s:\s+(.*)$" % word, log, re.M)
    if not m:
        return None
    line = m[-1]
    d = {"total": int(re.match(r"\s*(\d+)", line).group(1))}
    for n, k in re.findall(r"(\d+)\s+(passed|failed|skipped|failed as expected)", line):
        d[k] = int(n)
    return d
tc, asr = totals("test cases"), totals("assertions")
if tc is None and "All tests passed" in log:
    m = re.search(r"All tests passed \((\d+) assertions? in (\d+) test cases?\)", log)
    if m:
        asr = {"total": int(m.group(1))}
        tc = {"total": int(m.group(2))}
if tc is None:
    print("   no totals in the log (the CTS stopped early?): its last lines:")
    print("   " + "\n   ".join(log.strip().splitlines()[-8:]))
    sys.exit(1)
print("   test cases %d: %d passed, %d failed, %d skipped" %
      (tc["total"], tc.get("passed", tc["total"] - tc.get("failed", 0) - tc.get("skipped", 0)),
       tc.get("failed", 0), tc.get("skipped", 0)))
if asr:
    print("   assertions %d: %d passed, %d failed" %
          (asr["total"], asr.get("passed", asr["total"] - asr.get("failed", 0)), asr.get("failed", 0)))
failed = []
try:
    for case in ET.parse(sys.argv[2]).getroot().iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            name = case.get("name", "").split("/")[0]  # "TestCase/section/..." (classname is "global")
            if name not in failed:
                failed.append(name)
except (OSError, ET.ParseError) as e:
    print("   junit report unreadable: %s" % e)
for name in failed:
    print("   FAILED " + name)
sys.exit(1 if tc.get("failed", 0) else 0)
EOF
done
exit $status
