#!/bin/sh
# Seed corpora for the libFuzzer harnesses, in OUT/NAME (default
# BUILD/fuzz/corpus).
# Usage: tests/fuzz/make-corpus.sh BUILD [CAPTURES [OUT]]
# From hmd-synth (short captures, several profiles), a few hand-made inputs
# and, when CAPTURES exists, the first KB of the real captures decompressed
# (truncated captures are fine seeds). Nothing here is committed: the real
# captures' bytes stay out of the repository.
set -eu
build=$1; captures=${2:-}
synth=$build/hmd-synth
out=${3:-$build/fuzz/corpus}
[ -x "$synth" ] || { echo "make-corpus: $synth missing (make all first)" >&2; exit 1; }
rm -rf "$out"
for n in fuzz_imu_report fuzz_config fuzz_pcap fuzz_rec fuzz_api fuzz_transport; do mkdir -p "$out/$n"; done
tmp=$(mktemp -d /tmp/hmd-corpus-XXXXXX)
trap 'rm -rf "$tmp"' EXIT

# Synthesised captures: the config read (5 KB), then 20-50 ms of reports, so
# a seed stays under the harnesses' max_len (fuzz.mk) with its script.
i=0
for spec in "still 1 0.03" "look-around 2 0.05" "fast-turn 3 0.04" "shake 4 0.04" \
            "look-around 5 0.02 --clean" "still 6 0.02 --noiseless --clean"; do
    set -- $spec
    i=$((i + 1))
    "$synth" --profile "$1" --seed "$2" --seconds "$3" --no-truth ${4:-} ${5:-} \
        -o "$tmp/synth$i.pcap" >/dev/null
    cp "$tmp/synth$i.pcap" "$out/fuzz_pcap/synth-$1-$2.pcap"
done
# The API harness: capture, call script, u16 LE script length (see fuzz_api.c).
# api_seed OUT CAPTURE SCRIPT(printf format)
api_seed() {
    { cat "$2"; printf "$3"; } > "$1"
    n=$(printf "$3" | wc -c)
    printf "\\$(printf %03o $((n % 256)))\\$(printf %03o $((n / 256)))" >> "$1"
}
# Every area once: reads, locate near now, set_tracking, vsync and tick
# predictions, size, visibility mask, hidden-area mesh, LH1 pulses, an LH2
# report, stats, the light path's poses.
api_all='\050\003\000\001\020\000\004\001\002\003\005\000\001\001\000\005\002\001\005\000'
api_all="$api_all"'\006\002\000\020\006\003\001\001\006\004\000\002\007\005\001\000\020\000\001\002\000\010\000\001'
api_all="$api_all"'\007\000\002\240\000\001\002\003\004\005\006\007\010\002\001\007\377'
api_seed "$out/fuzz_api/noscript-synth1" "$tmp/synth1.pcap" ''
api_seed "$out/fuzz_api/script-synth2" "$tmp/synth2.pcap" "$api_all"
api_seed "$out/fuzz_api/script-synth5" "$tmp/synth5.pcap" '\003\015\001\062\006\004\001\002\006\006\000\010'

# The transport harness (see fuzz_transport.c): synth config, then ops.
printf '\000\000\000\000\000\000\004\000\006\200\000\000\001\064\040\005\000' > "$out/fuzz_transport/ops"
printf '\001\100\020\100\021' > "$out/fuzz_transport/features-from-input"

# Hand-made: a bare pcap header, a pcapng section header, an empty file.
printf '\324\303\262\241\002\000\004\000\000\000\000\000\000\000\000\000\000\000\004\000\334\000\000\000' \
    > "$out/fuzz_pcap/header-only.pcap"
printf '\n\r\r\n\034\000\000\000\115\074\053\032\001\000\000\000\377\377\377\377\377\377\377\377\034\000\000\000' \
    > "$out/fuzz_pcap/pcapng-shb.pcapng"
: > "$out/fuzz_pcap/empty"
gzip -9nc "$tmp/synth5.pcap" > "$out/fuzz_pcap/synth5.pcap.gz"

if [ -n "$captures" ] && [ -d "$captures" ]; then
    for f in "$captures"/*.pcap.gz "$captures"/*.pcap "$captures"/*.pcapng*; do
        [ -f "$f" ] || continue
        b=$(basename "$f"); b=${b%.gz}
        for kb in 16 64; do
            gzip -dcf "$f" | head -c $((kb * 1024)) > "$out/fuzz_pcap/real-$kb-$b" || true
        done
        api_seed "$out/fuzz_api/real-64-$b" "$out/fuzz_pcap/real-64-$b" "$api_all"
    done
    for f in "$captures"/*.rec.gz "$captures"/*.rec; do
        [ -f "$f" ] || continue
        b=$(basename "$f"); b=${b%.gz}
        # The head up to the CONFIG and the headset's first IMU lines; the
        # pose/lighthouse chatter is dropped to keep seeds small.
        gzip -dcf "$f" | awk '$3 == "CONFIG" || $3 == "i" || NR < 3' \
            | head -n 400 > "$out/fuzz_rec/real-$b" || true
        gzip -dcf "$f" | head -c 65536 > "$out/fuzz_rec/real-64-$b" || true
        head -n 40 "$out/fuzz_rec/real-$b" > "$out/fuzz_rec/real-short-$b"
        # Its CONFIG JSON, for the config harness.
        gzip -dcf "$f" | awk '$3 == "CONFIG" { $1 = $2 = $3 = ""; sub(/^ +/, ""); print; exit }' \
            > "$out/fuzz_config/rec-config-$b.json" || true
    done
fi

# Hand-made .rec: one IMU line before any CONFIG, a bad line.
printf '0.001 T20 i 1 2 3 4 5 6 7 8 9 10 11\n0.002 T20 CONFIG {}\n0.003 T20 i x\n' \
    > "$out/fuzz_rec/hand.rec"

# Report-level seeds and the synth config, cut out of a synthesised capture.
if command -v python3 >/dev/null 2>&1; then
    python3 - "$tmp/synth2.pcap" "$out" "$captures" <<'PY'
import struct, sys, zlib, os
path, out, captures = sys.argv[1], sys.argv[2], sys.argv[3]
data = open(path, 'rb').read()
endian = '<' if data[:4] in (b'\xd4\xc3\xb2\xa1', b'\x4d\x3c\xb2\xa1') else '>'
off, reports, chunks = 24, [], []
while off + 16 <= len(data):
    _, _, incl, _ = struct.unpack(endian + 'IIII', data[off:off + 16])
    rec = data[off + 16:off + 16 + incl]
    off += 16 + incl
    if len(rec) <= 64:
        continue
    typ, payload = rec[8:9], rec[64:]
    if typ == b'C' and payload[:1] == b'\x11' and len(payload) >= 2:
        chunks.append(payload[2:2 + payload[1]])
    elif payload[:1] in (b'\x20', b'\x25', b'\x03'):
        reports.append(payload)
z = b''.join(chunks)
if z:
    open(os.path.join(out, 'fuzz_config', 'synth-config.zlib'), 'wb').write(z)
    open(os.path.join(out, 'fuzz_config', 'synth-config.json'), 'wb').write(zlib.decompress(z))
    open(os.path.join(out, 'fuzz_config', 'synth-config-cut.zlib'), 'wb').write(z[:len(z) // 2])
# The same capture as pcapng (SHB, IDB with ns resolution, EPBs), first 200
# records: libpcap's other reader, and 64-bit timestamps.
def blk(t, body):
    body += bytes((-len(body)) % 4)
    n = len(body) + 12
    return struct.pack('<II', t, n) + body + struct.pack('<I', n)
ng = blk(0x0A0D0D0A, struct.pack('<IHHq', 0x1A2B3C4D, 1, 0, -1))
ng += blk(1, struct.pack('<HHI', 220, 0, 65535) + struct.pack('<HHB', 9, 1, 9) + bytes(3) + bytes(4))
off, k = 24, 0
while off + 16 <= len(data) and k < 200:
    sec, frac, incl, orig = struct.unpack(endian + 'IIII', data[off:off + 16])
    ts = sec * 1000000000 + frac
    ng += blk(6, struct.pack('<IIIII', 0, ts >> 32, ts & 0xffffffff, incl, orig) + data[off + 16:off + 16 + incl])
    off += 16 + incl
    k += 1
open(os.path.join(out, 'fuzz_pcap', 'synth2.pcapng'), 'wb').write(ng)
open(os.path.join(out, 'fuzz_api', 'synth2.pcapng'), 'wb').write(ng + b'\x05\x03\x02\x00')
# A .rec made from the synth config and IMU reports (the newest slot of each
# ring), so the .rec seeds reach the headset's stream without real captures.
import json as _json
if z:
    cfg = _json.dumps(_json.loads(zlib.decompress(z)), separators=(',', ':'))
    lines = ['0.000100 T20 CONFIG ' + cfg]
    k = 0
    for r in reports:
        if r[0] != 0x20 or len(r) != 52:
            continue
        slots = [r[1 + 17 * i:18 + 17 * i] for i in range(3)]
        sl = max(slots, key=lambda q: sum((q[16] - o[16]) % 256 in (1, 2) for o in slots))
        v = struct.unpack('<6hIB', sl)
        lines.append('%.6f T20 i 3 %d %d %d %d %d %d %d 0 0 0 %d' % (0.2 + 0.001 * k, v[6], v[0], v[1], v[2], v[3], v[4], v[5], v[7]))
        k += 1
        if k == 60:
            break
    open(os.path.join(out, 'fuzz_rec', 'synth.rec'), 'w').write('\n'.join(lines) + '\n')
imu = [r for r in reports if r[0] == 0x20][:40]
lc = [r for r in reports if r[0] == 0x25][:4]
def recs(kind, rs):
    return b''.join(bytes([kind, len(r) - 1]) + r[1:] for r in rs)
t = os.path.join(out, 'fuzz_transport')
open(os.path.join(t, 'imu-stream'), 'wb').write(b'\x00' + b''.join(b'\x00' + r for r in imu[:30]))
open(os.path.join(t, 'imu-lightcap-lost'), 'wb').write(b'\x00' + b''.join(b'\x00' + r for r in imu[:10]) + b''.join(b'\x01' + bytes([len(r)]) + r for r in lc) + b'\x00' + imu[10] + b'\x05\x00' + b'\x00' + imu[11])
d = os.path.join(out, 'fuzz_imu_report')
open(os.path.join(d, 'imu-run'), 'wb').write(recs(0, imu))
open(os.path.join(d, 'imu-raw'), 'wb').write(b''.join(bytes([1, len(r)]) + r for r in imu[:8]))
open(os.path.join(d, 'lightcap'), 'wb').write(b''.join(bytes([2, len(r)]) + r for r in lc))
open(os.path.join(d, 'status'), 'wb').write(bytes([3, 64, 3]) + bytes(63) + bytes([3, 3, 1, 1, 2]))
open(os.path.join(d, 'mixed'), 'wb').write(recs(0, imu[:5]) + b''.join(bytes([2, len(r)]) + r for r in lc[:1]) + recs(0, imu[5:10][::-1]))
for f in os.listdir(os.path.join(out, 'fuzz_config')):
    if f.endswith('.json') and f.startswith('rec-config'):
        j = open(os.path.join(out, 'fuzz_config', f), 'rb').read()
        if j:
            open(os.path.join(out, 'fuzz_config', f[:-5] + '.zlib'), 'wb').write(zlib.compress(j, 9))
PY
else
    echo "make-corpus: no python3: report and config seeds are only hand-made" >&2
fi
printf '\000\000' > "$out/fuzz_imu_report/two-zero"
printf 'x\234\003\000\000\000\000\001' > "$out/fuzz_config/empty.zlib"
printf '{"model_number":"Vive MV"}' > "$out/fuzz_config/min.json"
for n in fuzz_imu_report fuzz_config fuzz_pcap fuzz_rec fuzz_api fuzz_transport; do
    printf 'make-corpus: %-16s %3d files, %6d KB\n' $n "$(ls "$out/$n" | wc -l)" "$(du -sk "$out/$n" | cut -f1)"
done
