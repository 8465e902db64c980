#!/usr/bin/env python3
"""kinanim against the obvious alternatives, in the same run, on the same machine.

- filtering: scipy.signal.filtfilt(butter(2, 6 Hz at 100 Hz)) on N samples vs kinanim's
  lowpass (the `plain` convention: the same filter); and a (1e6 × 10) array filtered along
  axis 0 vs kinanim's lowpass_many (its channels four at a time, on every core);
- angles: what kinanim_kinematics::analyze computes for a 5-marker chain (segment vectors,
  lengths and unwrapped directions; each joint's α, θ by the paper's recurrence and clinical
  angle; the root's translation and rotation) written in numpy, vs analyze itself; the
  script first checks that both give the same series;
- C3D read: ezc3d.c3d(FILE) vs kinanim_io::read_trial(FILE).

Each side reports the best of REPEAT runs. Run from the repository root:
    python3 bench/compare.py [C3D_FILE]
It builds `cargo build --release --example bench_ops` first. Needs numpy, scipy, ezc3d.
"""
import math
import os
import subprocess
import sys
import time

import numpy as np
import scipy.signal

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.path.join(ROOT, "target", "release", "examples", "bench_ops")


def best(repeat, f):
    out = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t)
    return out


def kinanim(*args, sums=None):
    r = subprocess.run([EXE, *map(str, args)], check=True, capture_output=True, text=True)
    if sums is not None:
        sums.extend(float(x) for x in r.stderr.split())
    return float(r.stdout.strip())


def check_same(numpy_out, kinanim_sums):
    """The numpy script computes what kinanim does: each series' sum over the frames agrees to
    1e-12 a frame. The two atan2s differ by an ulp at times, and θ, the unwrapped directions
    and the rotation carry such differences on as sums (a random walk of ~1e-16 steps over a
    million frames: ~1e-13 a frame); a wrong formula is off by whole radians."""
    lengths, directions, joints, translation, rotation = numpy_out
    fsum = math.fsum  # exact sums, as bench_ops's compensated ones: the order of adding is out
    ours = [fsum(s) for s in lengths] + [fsum(s) for s in directions]
    for alpha, theta, flexion in joints:
        ours += [fsum(alpha), fsum(theta), fsum(flexion)]
    ours += [fsum(translation[:, 0]), fsum(translation[:, 1]), fsum(rotation)]
    assert len(ours) == len(kinanim_sums), (len(ours), len(kinanim_sums))
    frames = len(translation)
    for i, (a, b) in enumerate(zip(ours, kinanim_sums)):
        assert abs(a - b) <= 1e-12 * frames, f"series {i}: numpy {a!r}, kinanim {b!r}"


def signal(n):
    i = np.arange(n)
    t = i / 100.0
    return np.sin(t * 1.3) + 0.3 * np.cos(t * 7.1) + 0.01 * ((i * 7919) % 1000) / 1000.0


def chain(frames):
    t = np.arange(frames) / 100.0
    s = np.sin(t * 2.0)
    dirs = [np.full(frames, 1.45), -1.57 + 1.2 * s, -1.4 + 1.3 * s, -1.3 + 1.5 * s]
    lengths = [0.49, 0.32, 0.25, 0.18]
    p = np.zeros((frames, 2))
    p[:, 1] = 0.95
    pts = [p.copy()]
    for d, l in zip(dirs, lengths):
        p = p + l * np.stack([np.cos(d), np.sin(d)], axis=1)
        pts.append(p.copy())
    return pts


def wrap_pi(a):
    """Into (−π, π]."""
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def paper_unwrap(alpha):
    """θ by the paper's recurrence (first frame 0; a step past ±π replaced by the turn through it)."""
    d = np.diff(alpha)
    prev = alpha[:-1]
    step = np.where(np.abs(d) > np.pi, np.sign(prev) * (2 * np.pi - np.abs(alpha[1:]) - np.abs(prev)), d)
    return np.concatenate([[0.0], np.cumsum(step)])


def numpy_angles(pts):
    """What kinanim_kinematics::analyze computes for a planar 5-marker arm chain, the way numpy
    would: segment vectors, lengths, directions (unwrapped), the joint angles α, θ and the
    clinical flexion angle (unwrapped), and the root's translation and rotation."""
    v = [b - a for a, b in zip(pts[:-1], pts[1:])]
    lengths = [np.hypot(s[:, 0], s[:, 1]) for s in v]
    directions = [np.unwrap(np.arctan2(s[:, 1], s[:, 0])) for s in v]
    out = []
    # arm5's clinical rules: the shoulder aligned, the elbow and wrist straight, all counterclockwise.
    rules = [("aligned", 1.0), ("straight", 1.0), ("straight", 1.0)]
    for (a, b), (neutral, sense) in zip(zip(v[:-1], v[1:]), rules):
        cross = -a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0]
        dot = -(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
        alpha = np.arctan2(cross, dot)
        alpha = np.where(alpha == -np.pi, np.pi, alpha)
        theta = paper_unwrap(alpha)
        base = alpha if neutral == "aligned" else wrap_pi(alpha - np.pi)
        flexion = np.unwrap(wrap_pi(sense * base))
        out.append((alpha, theta, flexion))
    root = pts[0]
    translation = root - root[0]
    f = v[0][0]
    phi = np.arctan2(f[0] * v[0][:, 1] - f[1] * v[0][:, 0], f[0] * v[0][:, 0] + f[1] * v[0][:, 1])
    rotation = paper_unwrap(np.where(phi == -np.pi, np.pi, phi))
    return lengths, directions, out, translation, rotation


def main():
    subprocess.run(["cargo", "build", "--release", "--quiet", "--example", "bench_ops"], check=True, cwd=ROOT)
    rows = []
    n = 1_000_000
    x = signal(n)
    b, a = scipy.signal.butter(2, 6.0 / 50.0)
    rows.append(("filter 1e6 samples (filtfilt, 2nd order)", best(5, lambda: scipy.signal.filtfilt(b, a, x)), kinanim("filter", n, 5), n, "samples"))
    # (1e6 × 10): channel k is the signal shifted by k samples, as bench_ops builds it.
    c = 10
    base = signal(n + c)
    xs = np.stack([base[k : k + n] for k in range(c)], axis=1)
    rows.append(("filter (1e6 × 10), filtfilt(axis=0) / lowpass_many", best(3, lambda: scipy.signal.filtfilt(b, a, xs, axis=0)), kinanim("filter_many", f"{n}x{c}", 3), n * c, "samples"))
    frames = 1_000_000
    pts = chain(frames)
    sums = []
    ours = kinanim("angles", frames, 5, sums=sums)
    check_same(numpy_angles(pts), sums)
    rows.append(("angles of a 5-marker chain, 1e6 frames", best(3, lambda: numpy_angles(pts)), ours, frames, "frames"))
    c3d = sys.argv[1] if len(sys.argv) > 1 else None
    if c3d:
        try:
            import ezc3d

            size = os.path.getsize(c3d)
            rows.append((f"read {os.path.basename(c3d)} ({size / 1e6:.1f} MB)", best(5, lambda: ezc3d.c3d(c3d)), kinanim("c3d", c3d, 5), size / 1e6, "MB"))
        except ImportError:
            print("ezc3d missing: C3D comparison skipped", file=sys.stderr)
    print(f"{'operation':48} {'alternative':>12} {'kinanim':>10} {'ratio':>7}  kinanim throughput")
    for name, alt, ours, amount, unit in rows:
        print(f"{name:48} {alt * 1e3:10.2f}ms {ours * 1e3:8.2f}ms {alt / ours:6.1f}×  {amount / ours:,.0f} {unit}/s")


if __name__ == "__main__":
    main()
