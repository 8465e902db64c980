#!/usr/bin/env bash
# Seeds the fuzz corpora: copies the real files of the project's shared data (read-only, never
# committed: fuzz/corpus is gitignored) and writes a few small hand-made inputs.
#
#   fuzz/seed.sh                    # data from ../shared/data (beside the project) or
#   KINANIM_SHARED=/path fuzz/seed.sh   # from $KINANIM_SHARED/data
#
# Files larger than the target's -max_len would only be truncated by libFuzzer, so the big
# BVH and TRC files also get short copies (the header and the first frames, with the frame
# count fixed) that fit.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
shared="${KINANIM_SHARED:-$here/../../shared}"
data="$shared/data"
corpus="$here/corpus"
mkdir -p "$corpus"/{csv_text,trc,c3d,bvh}

if [ -d "$data" ]; then
    cp "$data"/text/*.txt "$corpus/csv_text/"
    cp "$data"/trc/*.trc "$corpus/trc/"
    cp "$data"/c3d/*.c3d "$corpus/c3d/"
    cp "$data"/bvh/*.bvh "$corpus/bvh/"
    rm -f "$corpus/csv_text/BMClab_BMC_LICENSE.txt"
    # Short copies: TRC header (5 lines, the blank 6th) and the first 20 rows.
    for f in "$data"/trc/*.trc; do
        head -n 26 "$f" > "$corpus/trc/short_$(basename "$f")"
    done
    # Short BVH: the hierarchy, MOTION, Frames: 3, Frame Time, and the first 3 frames.
    for f in "$data"/bvh/*.bvh; do
        awk '{ sub(/\r$/, "") }
             done { next }
             motion == 0 { print; if ($1 == "MOTION") motion = 1; next }
             motion == 1 && $1 == "Frames:" { print "Frames: 3"; next }
             motion == 1 && $1 == "Frame" { print; motion = 2; next }
             motion == 2 { print; if (++n == 3) done = 1 }' "$f" > "$corpus/bvh/short_$(basename "$f")"
    done
    # Copies are the seeds' own: writable, whatever the shared files' modes.
    chmod -R u+w "$corpus"
else
    echo "seed.sh: no $data (set KINANIM_SHARED); writing only the hand-made seeds" >&2
fi

# ---- Hand-made seeds ----
c="$corpus/csv_text"
printf '# units=cm sample_rate_hz=100\nframe,time_s,A_x,A_y,A_z,B_x,B_y,B_z\n1,0,1,2,3,,,\n2,0.01,1.5,2.5,3.5,4,5,6\n' > "$c/min3d.csv"
printf 'A_x,A_y\n1,2\n3,nan\n' > "$c/min2d.csv"
printf 'frame,time,"a,b_x","a,b_y"\r\n1,0.5,"1",2\r\n2,0.6,3,"4"\r\n' > "$c/quoted_crlf.csv"
printf 'mass_A\nt\tx\ty\n0\t1\t2\n0.1\t\t3\n0.2\t4\t5\n' > "$c/tracker.txt"
printf "'FRAME' 'TIME' 'HIP' 'KNEE'\n 'N' 'S' 'X' 'Y' 'X' 'Y'\n1 0 1 2 3 4\n2 0.014 1 2 3 4\n" > "$c/winter.txt"
printf 'Some prose\n-----\nTime Raw Noisy\n0 1 2\n0.02 1.5 2.5\n' > "$c/table.txt"

t="$corpus/trc"
printf 'PathFileType\t4\t(X/Y/Z)\tmin.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n60\t60\t2\t2\tmm\t60\t1\t2\nFrame#\tTime\tA\t\t\tB\t\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\n\n1\t0\t1\t2\t3\t4\t5\t6\t\n2\t0.0166667\t1\t2\t3\t\t\t\t\n' > "$t/min.trc"

b="$corpus/bvh"
printf 'HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT mixamorig:Spine\n\t{\n\t\tOFFSET 0 1.5 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 1 2 3 4 5 6 7 8\n0 1 2 3 4 5 6 7 -8.5e-1\n' > "$b/min.bvh"
printf '# kinanim\n:version 1.10\n:name fuzz\n:units\n  length 1.0\n  angle deg\n:root\n  order TX TY TZ RZ RX RY\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    id 1\n    name trunk\n    direction 0 1 0\n    length 0.5\n    axis 0 0 0 XYZ\n    dof rx ry rz\n  end\n  begin\n    id 2\n    name thigh\n    direction 0 -1 0\n    length 0.4\n    dof rz\n  end\n:hierarchy\n  begin\n    root trunk\n    trunk thigh\n  end\n' > "$b/min.asf"
printf '#!OML:ASF fuzz.asf\n:FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 1 0 5 0 0\ntrunk 0 0 10\nthigh -20\n2\nroot 0.1 1 0 6 0 0\ntrunk 0 0 11\nthigh -21\n' > "$b/min.amc"

# Small C3D files (2 points, 3 frames, 1 analog channel at 2 samples per frame) in each number
# format: Intel integer and float, DEC float, SGI/MIPS integer.
if command -v python3 > /dev/null; then
    python3 - "$corpus/c3d" <<'PY'
import struct, sys
out = sys.argv[1]

def f32(proc, x):
    if proc == "dec":
        if x == 0:
            return b"\0\0\0\0"
        bits = struct.unpack("<I", struct.pack("<f", x * 4))[0]
        return struct.pack("<HH", bits >> 16, bits & 0xFFFF)
    return struct.pack(">f" if proc == "mips" else "<f", x)

def i16(proc, x):
    return struct.pack(">h" if proc == "mips" else "<h", x)

def build(proc, scale):
    e = ">" if proc == "mips" else "<"
    rate, frames, points, spf = 50.0, 3, 2, 2
    def param(gid, name, kind, dims, data, desc=b""):
        name = name.encode()
        body = struct.pack("b", kind) + bytes([len(dims)]) + bytes(dims) + data + bytes([len(desc)]) + desc
        return (struct.pack("bb", len(name), gid), name, body)
    def group(gid, name, desc=b""):
        name = name.encode()
        return (struct.pack("bb", len(name), -gid), name, bytes([len(desc)]) + desc)
    floats = lambda xs: b"".join(f32(proc, x) for x in xs)
    ints = lambda xs: b"".join(i16(proc, x) for x in xs)
    chars = lambda strs, w: b"".join(s.ljust(w).encode() for s in strs)
    recs = [
        group(1, "POINT", b"3-D point parameters"),
        param(1, "USED", 2, [], ints([points])),
        param(1, "SCALE", 4, [], floats([scale])),
        param(1, "RATE", 4, [], floats([rate])),
        param(1, "FRAMES", 2, [], ints([frames])),
        param(1, "DATA_START", 2, [], ints([4])),
        param(1, "UNITS", -1, [2], chars(["mm"], 2)),
        param(1, "LABELS", -1, [4, 2], chars(["RKNE", "LKNE"], 4)),
        group(2, "ANALOG"),
        param(2, "USED", 2, [], ints([1])),
        param(2, "RATE", 4, [], floats([rate * spf])),
        param(2, "SCALE", 4, [1], floats([0.5])),
        param(2, "OFFSET", 2, [1], ints([2])),
        param(2, "GEN_SCALE", 4, [], floats([1.0])),
        param(2, "LABELS", -1, [3, 1], chars(["EMG"], 3)),
        param(2, "UNITS", -1, [1, 1], chars(["V"], 1)),
        param(2, "FORMAT", -1, [6], chars(["SIGNED"], 6)),
        group(3, "TRIAL"),
        param(3, "ACTUAL_START_FIELD", 2, [2], ints([1, 0])),
        param(3, "ACTUAL_END_FIELD", 2, [2], ints([3, 0])),
    ]
    section = b""
    for k, (head, name, body) in enumerate(recs):
        last = k == len(recs) - 1
        nxt = 0 if last else 2 + len(body)
        section += head + name + struct.pack(e + "h", nxt) + body
    params = bytes([1, 0x50, 2, {"intel": 84, "dec": 85, "mips": 86}[proc]]) + section
    params = params.ljust(1024, b"\0")
    header = bytearray(512)
    header[0], header[1] = 2, 0x50
    for k, v in {1: points, 2: spf, 3: 1, 4: frames, 5: 10, 8: 4, 9: spf}.items():
        header[2 * k:2 * k + 2] = i16(proc, v)
    header[12:16] = f32(proc, scale)
    header[20:24] = f32(proc, rate)
    data = b""
    for fr in range(frames):
        for pt in range(points):
            xyz = [100.0 * (pt + 1) + fr, 200.0 + fr, 300.0 - fr]
            residual = -1.0 if (fr == 1 and pt == 1) else 0.0
            if scale < 0:
                data += floats(xyz + [residual])
            else:
                data += ints([round(v / scale) for v in xyz] + [int(residual)])
        analog = [10 * fr + s for s in range(spf)]
        data += floats(analog) if scale < 0 else ints(analog)
    return bytes(header) + params + data.ljust(512 * ((len(data) + 511) // 512), b"\0")

for proc, scale in [("intel", 0.1), ("intel", -0.1), ("dec", -0.1), ("mips", 0.1)]:
    kind = "float" if scale < 0 else "int"
    with open(f"{out}/min_{proc}_{kind}.c3d", "wb") as f:
        f.write(build(proc, scale))
PY
else
    echo "seed.sh: no python3; skipped the hand-made C3D seeds" >&2
fi
for d in "$corpus"/*/; do echo "$(basename "$d"): $(ls "$d" | wc -l) files"; done
