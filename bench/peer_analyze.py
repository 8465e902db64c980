#!/usr/bin/env python3
"""A numpy/scipy peer of `kinanim analyze DIR --filter 6 --out OUT`, for timing the whole command.

What a researcher would write in Python to do the same job on a folder of planar throw trials
(kinanim's wide CSV: `# units=m sample_rate_hz=30 target_m=5,1`, then
`frame,time_s,hip_x,hip_y,…,finger_x,finger_y,ball_x,ball_y`), with kinanim's definitions:

- read each CSV with numpy; low-pass the body markers (not the ball) with scipy.signal:
  `butter(2, …)` at Winter's corrected cutoff `atan(tan(π fc/fs) / (√2 − 1)^¼)·fs/π` (so the
  dual pass is −3 dB at fc), run by `filtfilt` with its defaults (odd extension of 9 samples,
  `lfilter_zi` scaled by the first sample of each pass): exactly kinanim's edge handling;
- the arm5 chain hip → shoulder → elbow → wrist → finger: segment vectors, lengths (mean, SD),
  segment angles unwrapped; joint angles α = atan2(−v_in × v_out, ⟨−v_in, v_out⟩) in (−π, π],
  θ by the paper's recurrence, the clinical flexion angle (shoulder: aligned, α; elbow and wrist:
  straight, α − 180° wrapped; all counterclockwise), the root's translation and the trunk's
  rotation; the chain rebuilt from those with mean lengths (reconstruction RMS per marker);
- the release: kinanim's detection from the ball's separation from the finger, the instant
  between frames where the fitted flight leaves the hand's path (rebuilt from the chain's angles),
  the `fit` (least-squares projectile, g = 9.81), `paper` and `finger` estimators, the outcome at
  the file's target, the free-g gravity check;
- `trial_NNN.json` (the keys and nesting of kinanim's, indent 2), `trial_NNN.angles.csv` and
  `session_summary.csv`, each written to a temporary name, fsynced, renamed (kinanim's
  durability promise), the folder fsynced at the end.

Usage:
    python3 bench/peer_analyze.py DIR --filter 6 --out OUT [--jobs N] [--sync file|fs]
    python3 bench/peer_analyze.py --compare OUT_PEER OUT_KINANIM

`--sync file` (the default) fsyncs each file before its rename; `--sync fs` does what kinanim
does (every file written, one syncfs of the file system, then the renames). `--jobs N` analyses
the trials in N processes (kinanim uses every core); the default is one, as a script would.
`--compare` prints, per numeric series, the largest |peer − kinanim| over all trials.
Needs numpy and scipy only.
"""
import argparse
import json
import math
import os
import sys
from decimal import Decimal

import numpy as np
from scipy import signal

G = 9.81  # m/s², kinanim_ball::G_M_PER_S2
CHAIN = ["hip", "shoulder", "elbow", "wrist", "finger"]
SEGMENTS = ["trunk", "upper_arm", "forearm", "hand"]
JOINTS = CHAIN[1:-1]
# arm5's clinical rules: (neutral, flexion sense) per joint.
CLINICAL = [("aligned", "counterclockwise"), ("straight", "counterclockwise"), ("straight", "counterclockwise")]
FIT_FRAMES = 10  # K: the fit uses frames after R up to R + K + 1
MIN_SAMPLES_FOR_FREE_G = 8
TAU = 2.0 * math.pi


# --------------------------------------------------------------------------------------------
# Reading


def read_trial(path):
    """The trial's metadata, frame numbers, times and per-marker (n, 2) positions in metres."""
    with open(path) as f:
        lines = f.read().splitlines()
    units, rate, target, warnings = "m", None, None, []
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        ignored = []
        for w in lines[k].lstrip().lstrip("#").split():
            key, eq, value = w.partition("=")
            if not eq:
                if w != "kinanim":
                    ignored.append(w)
            elif key.lower() == "units":
                units = value
            elif key.lower() == "sample_rate_hz":
                rate = float(value)
            elif key.lower() == "target_m":
                target = [float(v) for v in value.split(",")]
            elif key.lower() == "up":
                pass  # the up axis: planar data are in the picture plane as they are
            else:
                ignored.append(w)
        if ignored:
            words = ", ".join(json.dumps(w) for w in ignored)
            warnings.append(f"line {k + 1}: ignored {words} in the # line (known keys: units=, sample_rate_hz=, up=, target_m=)")
        k += 1
    header = [c.strip() for c in lines[k].split(",")]
    data = np.genfromtxt(lines[k + 1:], delimiter=",", dtype=float)  # empty cells: NaN
    data = np.atleast_2d(data)
    per_metre = {"m": 1.0, "cm": 100.0, "mm": 1000.0}[units]
    cols = {c.lower(): i for i, c in enumerate(header)}
    frames = data[:, cols["frame"]].astype(np.int64) if "frame" in cols else np.arange(1, len(data) + 1)
    times = data[:, cols["time_s"]] if "time_s" in cols else None
    if rate is None:
        rate = 1.0 / np.median(np.diff(times))
    markers = {}
    for i, c in enumerate(header):
        if c.lower().endswith("_x") and i + 1 < len(header) and header[i + 1].lower().endswith("_y"):
            if i + 2 < len(header) and header[i + 2].lower().endswith("_z") and header[i + 2][:-2] == c[:-2]:
                raise SystemExit(f"{path}: 3-D data; this peer handles planar trials only")
            markers[c[:-2]] = data[:, i:i + 2] / per_metre
    return {
        "units": units,
        "rate": float(rate),
        "target": target,
        "frames": frames,
        "start": float(times[0]) if times is not None else 0.0,
        "markers": markers,
        "warnings": warnings,
    }


# --------------------------------------------------------------------------------------------
# Filtering


def winter_butter(cutoff_hz, fs):
    """butter(2) designed so that the dual pass (filtfilt) is −3 dB at cutoff_hz (Winter)."""
    c = (math.sqrt(2.0) - 1.0) ** 0.25
    single = math.atan(math.tan(math.pi * cutoff_hz / fs) / c) * fs / math.pi
    return signal.butter(2, single / (fs / 2.0))


def present_runs(ok):
    """(start, end) of each run of True in a boolean array."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.astype(np.int8), [0]))))
    return list(zip(edges[::2], edges[1::2]))


def lowpass(x, b, a):
    """filtfilt along axis 0, each run of present samples of each column on its own."""
    ok = np.isfinite(x)
    if ok.all() and len(x) > 9:
        return signal.filtfilt(b, a, x, axis=0)
    y = np.full_like(x, np.nan)
    for j in range(x.shape[1]):
        for s, e in present_runs(ok[:, j]):
            n = e - s
            y[s:e, j] = x[s:e, j] if n < 2 else signal.filtfilt(b, a, x[s:e, j], padlen=min(9, n - 1))
    return y


def interior_gaps(ok):
    runs = present_runs(ok)
    return [(runs[i][1], runs[i + 1][0]) for i in range(len(runs) - 1)]


# --------------------------------------------------------------------------------------------
# Kinematics


def wrap_pi(a):
    """Into (−π, π]."""
    w = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))
    return np.where(w <= -np.pi, w + 2.0 * np.pi, np.where(w > np.pi, w - 2.0 * np.pi, w))


def signed_angle(a, b):
    """The signed angle from a to b (arrays of (n, 2)), in (−π, π]."""
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    t = np.arctan2(cross, dot)
    return np.where(t == -np.pi, np.pi, t)


def unwrap_continuous(a):
    """numpy.unwrap over the present values; NaN stays."""
    out = np.full_like(a, np.nan)
    ok = ~np.isnan(a)
    if ok.any():
        out[ok] = np.unwrap(a[ok])
    return out


def unwrap_paper(alpha):
    """θ₁ = 0, θₙ = θₙ₋₁ + (αₙ − αₙ₋₁), the step replaced by sign(αₙ₋₁)(2π − |αₙ| − |αₙ₋₁|)
    where α passes through ±π; across gaps from the last present angle."""
    out = np.full_like(alpha, np.nan)
    ok = ~np.isnan(alpha)
    a = alpha[ok]
    if a.size == 0:
        return out
    prev, d = a[:-1], np.diff(a)
    passing = np.copysign(1.0, prev) * (2.0 * np.pi - np.abs(a[1:]) - np.abs(prev))
    step = np.where(np.abs(d) > np.pi, passing, d)
    out[ok] = np.concatenate(([0.0], np.cumsum(step)))
    return out


def clinical(alpha, neutral):
    """arm5's clinical angle (all its joints flex counterclockwise)."""
    if neutral == "aligned":
        return wrap_pi(alpha)
    return wrap_pi(wrap_pi(alpha - np.pi))


def mean_sd(x):
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    return float(np.mean(x)), float(np.std(x))


def kinematics(points):
    """points: (5, n, 2) chain positions, root first."""
    n = points.shape[1]
    warnings = []
    vectors = points[1:] - points[:-1]  # (4, n, 2)
    lengths = np.sqrt(vectors[..., 0] ** 2 + vectors[..., 1] ** 2)
    segs = []
    for s in range(len(SEGMENTS)):
        ln = lengths[s]
        coincident = ln < 1e-9
        if coincident.any():
            warnings.append(
                f"segment {SEGMENTS[s]} ({CHAIN[s]} → {CHAIN[s + 1]}) is shorter than 1e-9 m in {int(coincident.sum())} "
                "frame(s): those frames' angles are missing"
            )
            ln[coincident] = np.nan
        mean, sd = mean_sd(ln)
        if mean > 0 and sd / mean > 0.10:
            warnings.append(
                f"segment {SEGMENTS[s]} ({CHAIN[s]} → {CHAIN[s + 1]}) varies in length by {100 * sd / mean:.0f} % "
                f"(SD/mean {sd:.4f} m / {mean:.4f} m): a wrong plane (see --plane), movement out of the plane, "
                "or a swapped or mislabelled marker"
            )
        raw = np.where(np.isfinite(ln), np.arctan2(vectors[s, :, 1], vectors[s, :, 0]), np.nan)
        segs.append({"mean": mean, "sd": sd, "angle": unwrap_continuous(raw)})
    chain_m = sum(s["mean"] for s in segs if math.isfinite(s["mean"]))
    if chain_m > 5.0 or 0.0 < chain_m < 0.02:
        warnings.append(f"the chain's segments add up to {chain_m:.4f} m, not a body's size: check the length unit (--units)")
    joints = []
    for j, (neutral, _) in enumerate(CLINICAL):
        v_in, v_out = vectors[j], vectors[j + 1]
        long_enough = (lengths[j] >= 1e-9) & (lengths[j + 1] >= 1e-9)
        alpha = np.where(long_enough, signed_angle(-v_in, v_out), np.nan)
        flexion = unwrap_continuous(np.where(np.isnan(alpha), np.nan, clinical(alpha, neutral)))
        joints.append({"alpha": alpha, "theta": unwrap_paper(alpha), "flexion": flexion})
        beyond = flexion[np.abs(flexion) > np.pi + 1e-9]
        if beyond.size:
            worst = beyond[np.argmax(np.abs(beyond))]
            warnings.append(
                f"joint {JOINTS[j]}'s clinical angle reaches {math.degrees(worst):.1f}°, past a full fold: swapped or "
                "mislabelled markers, the other body side, or the wrong plane"
            )
    root = points[0]
    present_root = np.flatnonzero(np.isfinite(root[:, 0]))
    first_root = root[present_root[0]] if present_root.size else np.array([np.nan, np.nan])
    translation = root - first_root
    trunk_ok = np.flatnonzero(np.isfinite(lengths[0]))
    if trunk_ok.size:
        first_trunk = np.broadcast_to(vectors[0, trunk_ok[0]], (n, 2))
        phi = np.where(np.isfinite(lengths[0]), signed_angle(first_trunk, vectors[0]), np.nan)
    else:
        phi = np.full(n, np.nan)
    rotation = unwrap_paper(phi)

    # Reconstruction: forward kinematics from the root, the trunk's rotation, α and mean lengths.
    means = [s["mean"] for s in segs]
    base_dir = math.atan2(vectors[0, trunk_ok[0], 1], vectors[0, trunk_ok[0], 0]) if trunk_ok.size else math.nan
    p = first_root + translation
    direction = base_dir + rotation
    rebuilt = [p]
    for k, length in enumerate(means):
        if k > 0:
            direction = direction + (np.pi + joints[k - 1]["alpha"])
        p = np.stack([p[:, 0] + length * np.cos(direction), p[:, 1] + length * np.sin(direction)], axis=1)
        rebuilt.append(p)
    rms = []
    for k in range(len(CHAIN)):
        e2 = (points[k, :, 0] - rebuilt[k][:, 0]) ** 2 + (points[k, :, 1] - rebuilt[k][:, 1]) ** 2
        e2 = e2[np.isfinite(e2)]
        rms.append(math.sqrt(float(np.mean(e2))) if e2.size else math.nan)
    return {
        "segments": segs,
        "joints": joints,
        "translation": translation,
        "rotation": rotation,
        "rms": rms,
        "warnings": warnings,
    }


# --------------------------------------------------------------------------------------------
# Release (kinanim-ball): detection, the instant between frames, the estimators, the outcome


def present(p):
    return math.isfinite(p[0]) and math.isfinite(p[1])


def fit_projectile(t, pos, t_ref, g=None):
    """Least squares: x linear in τ = t − t_ref, y quadratic (g free, g=None) or y + ½gτ² linear.
    Returns (position, velocity, g, rms residual, samples) at t_ref, or None."""
    need = 3 if g is None else 2
    if len(t) < need:
        return None
    tau = np.asarray(t, dtype=float) - t_ref
    pos = np.asarray(pos, dtype=float)
    if g is None:
        try:
            a1 = np.vander(tau, 2, increasing=True)
            x0, vx = np.linalg.solve(a1.T @ a1, a1.T @ pos[:, 0])
            a2 = np.vander(tau, 3, increasing=True)
            y0, vy, c2 = np.linalg.solve(a2.T @ a2, a2.T @ pos[:, 1])
        except np.linalg.LinAlgError:
            return None
        g = -2.0 * c2
    else:
        # Straight-line regression of x and of y + ½gτ² on τ, from the sums.
        ys = np.stack([pos[:, 0], pos[:, 1] + 0.5 * g * tau * tau])
        n, st, stt = len(tau), tau.sum(), (tau * tau).sum()
        det = n * stt - st * st
        if not abs(det) > 1e-300:
            return None
        sy, sty = ys.sum(axis=1), ys @ tau
        (vx, vy) = (n * sty - st * sy) / det
        (x0, y0) = (sy - np.array([vx, vy]) * st) / n
    px = x0 + vx * tau
    py = y0 + vy * tau - 0.5 * g * tau * tau
    rms = math.sqrt(float(np.mean((px - pos[:, 0]) ** 2 + (py - pos[:, 1]) ** 2)))
    return {"p": [float(x0), float(y0)], "v": [float(vx), float(vy)], "g": float(g), "rms": rms, "samples": len(t)}


def after(state, tau, g):
    """(position, velocity) of the projectile tau seconds after state."""
    (x, y), (vx, vy) = state["p"], state["v"]
    return [x + vx * tau, y + vy * tau - 0.5 * g * tau * tau], [vx, vy - g * tau]


def release_from_ball(ball, finger, fs):
    """The last frame with the ball in hand, from its separation from the finger (kinanim's rule:
    the flight's run, its noise from the tail, a walk back while earlier samples fit the
    projectile through the later ones, twice; then on the frame or between frames)."""
    ok_b = np.isfinite(ball).all(axis=1)
    both = ok_b & np.isfinite(finger).all(axis=1)
    d = np.where(both, np.hypot(ball[:, 0] - finger[:, 0], ball[:, 1] - finger[:, 1]), np.nan)
    if not both.any():
        return None
    m = int(np.nanargmax(d))
    if d[m] < 0.10:
        return None
    start, end = m, m
    while start > 0 and ok_b[start - 1]:
        start -= 1
    while end + 1 < len(ball) and ok_b[end + 1]:
        end += 1
    t = np.arange(len(ball)) / fs

    def fit_over(first, g=None, t_ref=None):
        return fit_projectile(t[first:end + 1], ball[first:end + 1], t[end] if t_ref is None else t_ref, g)

    run = end - start + 1
    limit = max(0.3 * d[m], 0.05)
    away = 0
    for i in range(end, start - 1, -1):
        if not (np.isfinite(d[i]) and d[i] >= limit):
            break
        away += 1
    tail = min(run, max(run // 3, 6)) if away >= MIN_SAMPLES_FOR_FREE_G else min(max(away, 3), run)
    tail_fit = fit_over(end + 1 - tail) if tail >= MIN_SAMPLES_FOR_FREE_G else fit_over(end + 1 - tail, G)
    threshold = max(4.0 * (tail_fit["rms"] if tail_fit else 0.0), 0.001)

    def plausible(g):
        return g if math.isfinite(g) and g > 0 else G

    def walk(g):
        first = max(end - 3, start)
        while first > start:
            last = min(end, first + 12)
            fit = fit_projectile(t[first:last + 1], ball[first:last + 1], t[first - 1], g)
            if fit is None:
                break
            q = ball[first - 1]
            if math.hypot(fit["p"][0] - q[0], fit["p"][1] - q[1]) > threshold:
                break
            first -= 1
        return first

    first_pass = walk(plausible(tail_fit["g"] if tail_fit else G))
    flight = fit_over(first_pass) if end + 1 - first_pass >= MIN_SAMPLES_FOR_FREE_G else None
    first = walk(plausible(flight["g"])) if flight else first_pass
    before = d[max(first - 5, 0):first]
    before = np.sort(before[np.isfinite(before)])
    carried = before[len(before) // 2] if before.size else 0.0
    at_finger = np.isfinite(d[first]) and d[first] - carried <= max(threshold, 0.01)
    return first if at_finger or first == 0 else first - 1


NODE_SETS = [(-1, 0, 1, 2), (-1, 0, 1), (0, 1, 2), (0, 1)]


def interpolant(value_at):
    """The polynomial in u (frames from r) through the first node set around r whose values all
    exist: the cubic through r − 1 … r + 2, else a quadratic, else the line through r, r + 1.
    Coefficients, lowest first, padded to four rows: (4,) or (4, 2). None without nodes."""
    for ks in NODE_SETS:
        vals = [value_at(k) for k in ks]
        if all(v is not None for v in vals):
            c = np.linalg.solve(np.vander(np.array(ks, dtype=float), len(ks), increasing=True), np.array(vals))
            return np.concatenate([c, np.zeros((4 - len(ks),) + c.shape[1:])])
    return None


def track_at(track, i):
    return track[i] if 0 <= i < len(track) and present(track[i]) else None


def chain_path(chain, r):
    """The chain's root position and each segment's angle (unwrapped about frame r's) and length,
    as polynomials in u between frames r and r + 1: a (4, 2 + 2S) coefficient matrix, or None.
    A turning arm is smooth in its angles, not in its end point's coordinates."""
    root = interpolant(lambda k: track_at(chain[0], r + k))
    if root is None:
        return None
    angles, lengths = [], []
    for a, b in zip(chain[:-1], chain[1:]):
        def vec_at(k, a=a, b=b):
            pa, pb = track_at(a, r + k), track_at(b, r + k)
            return None if pa is None or pb is None else pb - pa

        base = vec_at(0)
        if base is None:
            return None
        base_angle = math.atan2(base[1], base[0])

        def angle_at(k):
            v = vec_at(k)
            if v is None:
                return None
            raw = math.atan2(v[1], v[0]) - base_angle
            return base_angle + raw - TAU * math.copysign(math.floor(abs(raw / TAU) + 0.5), raw)

        def length_at(k):
            v = vec_at(k)
            return None if v is None else math.sqrt(v[0] * v[0] + v[1] * v[1])

        ang, ln = interpolant(angle_at), interpolant(length_at)
        if ang is None or ln is None:
            return None
        angles.append(ang)
        lengths.append(ln)
    return np.column_stack([root] + angles + lengths)


class Poly:
    """Polynomials in u (lowest coefficient first, up to cubics), one per column, with their
    derivatives: evaluated at many u at once by one matrix product each."""

    def __init__(self, coef):
        self.coef = coef  # (4, Q)
        self.dcoef = coef[1:] * np.array([1.0, 2.0, 3.0])[:, None]  # (3, Q)

    def at(self, u, fs):
        pw = u[:, None] ** np.arange(4)
        return pw @ self.coef, (pw[:, :3] @ self.dcoef) * fs


def chain_at(path, u, fs):
    """The finger's position and velocity (complex, x + iy), the hand's angle and angular rate at
    u: the root plus each segment, length × e^(iψ), its velocity (l′ + i l ψ′) e^(iψ)."""
    val, rate = path.at(u, fs)
    s = (val.shape[1] - 2) // 2
    psi, psi_rate = val[:, 2:2 + s], rate[:, 2:2 + s]
    ln, ln_rate = val[:, 2 + s:], rate[:, 2 + s:]
    e = np.exp(1j * psi)
    p = val[:, 0] + 1j * val[:, 1] + (ln * e).sum(axis=1)
    v = rate[:, 0] + 1j * rate[:, 1] + ((ln_rate + 1j * ln * psi_rate) * e).sum(axis=1)
    return p, v, psi[:, -1], psi_rate[:, -1]


def release_instant(ball, finger, chain, r_guess, fs, candidates):
    """For each candidate last-in-hand frame R: the projectile fitted to the ball after R (g =
    9.81), the ball carried by the hand between R and R + 1 (the chain's path plus the ball's
    offset from the finger at R, turned with the hand); the instant minimizing
    |B − C|² + (|B′ − C′| / fs)², by a dense scan and a golden section. The least misfit wins."""
    best = None
    for dr in candidates:
        r = r_guess + dr
        if r < 0 or r + 1 >= len(ball):
            continue
        end = min(r + FIT_FRAMES + 1, len(ball) - 1)
        idx = [i for i in range(r + 1, end + 1) if present(ball[i])]
        if len(idx) < 3:
            continue
        fit = fit_projectile(np.array(idx) / fs, ball[idx], r / fs, G)
        if fit is None or not present(ball[r]):
            continue
        ball_r = ball[r]
        finger_r = finger[r] if present(finger[r]) else None
        in_hand = (ball[r - 2], ball[r - 1]) if r >= 2 and present(ball[r - 2]) and present(ball[r - 1]) else None
        if finger_r is None and in_hand is None:
            continue
        if finger_r is None:
            off = math.hypot(fit["p"][0] - ball_r[0], fit["p"][1] - ball_r[1])
            if off <= max(3.0 * fit["rms"], 0.003):
                continue
        offset = 0j if finger_r is None else complex(*(ball_r - finger_r))
        coef = chain_path(chain, r) if len(chain) >= 2 else None
        path = None if coef is None or finger_r is None else Poly(coef)
        if path is None:
            if finger_r is None:  # the ball's own in-hand parabola through R − 2, R − 1, R
                a, b = in_hand
                d1, d2 = ball_r - b, ball_r - 2.0 * b + a
                carrier = Poly(np.stack([ball_r, d1 + d2 / 2.0, d2 / 2.0, np.zeros(2)]))
            else:  # the finger's own coordinates
                c = interpolant(lambda k: track_at(finger, r + k))
                if c is None:
                    continue
                carrier = Poly(c)
        a0 = None if path is None else chain_at(path, np.zeros(1), fs)[2][0]

        def carried_at(u):
            """The ball as the hand carries it at u: position and velocity (complex)."""
            if path is None:
                val, rate = carrier.at(u, fs)
                return val[:, 0] + 1j * val[:, 1] + offset, rate[:, 0] + 1j * rate[:, 1]
            f, fd, a, w = chain_at(path, u, fs)
            o = offset * np.exp(1j * (a - a0))
            return f + o, fd + 1j * w * o

        (x0, y0), (vx, vy), g = fit["p"], fit["v"], fit["g"]

        def misfit(u):
            carried, carried_v = carried_at(u)
            tau = u / fs
            b = (x0 + vx * tau) + 1j * (y0 + vy * tau - 0.5 * g * tau * tau)
            bv = vx + 1j * (vy - g * tau)
            return np.abs(b - carried) ** 2 + np.abs(bv - carried_v) ** 2 / (fs * fs)

        steps = 64
        grid = np.arange(steps + 1) / steps
        u0 = grid[int(np.argmin(misfit(grid)))]
        lo, hi = max(u0 - 1.0 / steps, 0.0), min(u0 + 1.0 / steps, 1.0)
        phi = (math.sqrt(5.0) - 1.0) / 2.0
        for _ in range(60):
            a, b = hi - phi * (hi - lo), lo + phi * (hi - lo)
            fa, fb = misfit(np.array([a, b]))
            if fa <= fb:
                hi = b
            else:
                lo = a
        u = np.array([0.5 * (lo + hi)])
        cost = float(misfit(u)[0]) + fit["rms"] ** 2
        tau = float(u[0]) / fs
        pos, vel = after(fit, tau, g)
        carried, carried_v = carried_at(u)
        instant = {
            "time": r / fs + tau,
            "frame": r + 1 if u[0] >= 1.0 - 1e-9 else r,
            "fit": dict(fit, p=pos, v=vel),
            "carried": {"p": [carried[0].real, carried[0].imag], "v": [carried_v[0].real, carried_v[0].imag]},
        }
        if best is None or cost < best[0]:
            best = (cost, instant)
    return None if best is None else best[1]


def paper_estimate(pos, r, fs):
    """The paper's eqs. (4)–(5), corrected: mean of the R→R+1 and R+2→R+3 velocities plus g·t at
    the intervals' midpoints."""
    if r + 3 >= len(pos) or not all(present(pos[r + k]) for k in range(4)):
        return None
    p0, p1, p2, p3 = (pos[r + k] for k in range(4))
    t1, t3 = 0.5 / fs, 2.5 / fs
    vx = ((p1[0] - p0[0]) * fs + (p3[0] - p2[0]) * fs) / 2.0
    vy = ((p1[1] - p0[1]) * fs + G * t1 + (p3[1] - p2[1]) * fs + G * t3) / 2.0
    return {"p": p0.tolist(), "v": [vx, vy]}


def finger_estimate(finger, r, fs):
    if not present(finger[r]):
        return None
    prev = finger[r - 1] if r >= 1 and present(finger[r - 1]) else None
    nxt = finger[r + 1] if r + 1 < len(finger) and present(finger[r + 1]) else None
    p0 = finger[r]
    if prev is not None and nxt is not None:
        v = (nxt - prev) * fs / 2.0
    elif nxt is not None:
        v = (nxt - p0) * fs
    elif prev is not None:
        v = (p0 - prev) * fs
    else:
        return None
    return {"p": p0.tolist(), "v": v.tolist()}


def fit_estimate(ball, r, fs):
    idx = [i for i in range(r, min(r + FIT_FRAMES + 1, len(ball))) if present(ball[i])]
    return fit_projectile((np.array(idx) - r) / fs, ball[idx], 0.0, G)


def outcome(state, target):
    """Where the projectile meets the wall x = target x."""
    (x0, _), (vx, _) = state["p"], state["v"]
    if vx <= 0.0 or x0 > target[0]:
        return None
    t = (target[0] - x0) / vx
    p, _ = after(state, t, G)
    return {"miss": p[1] - target[1], "time": t}


def gravity_check(ball, r, fs):
    """g fitted freely to the contiguous flight after R (at least four samples)."""
    idx = []
    for i in range(r + 1, len(ball)):
        if not present(ball[i]):
            break
        idx.append(i)
    if len(idx) < 4:
        return None
    fit = fit_projectile((np.array(idx) - r) / fs, ball[idx], 0.0, None)
    return None if fit is None else fit["g"]


def analyze_release(ball, chain, fs, target):
    finger = chain[-1]
    index = release_from_ball(ball, finger, fs)
    if index is None:
        raise ValueError("no release found: the ball never separates 10 cm from the finger (are the units right? see --units)")
    candidates = range(-1, 2) if present(finger[index]) else range(-3, 2)
    instant = release_instant(ball, finger, chain, index, fs, candidates)
    if instant is not None:
        index = instant["frame"]
    time_s = instant["time"] if instant else index / fs
    paper = paper_estimate(ball, index, fs)
    fit = instant["fit"] if instant else fit_estimate(ball, index, fs)
    finger_state = instant["carried"] if instant else finger_estimate(finger, index, fs)
    if fit is None:
        raise ValueError(f"release method fit cannot be computed at frame index {index}: too few ball samples from frame R on")
    warnings = []
    out = outcome(fit, target) if target else None
    if target and out is None:
        warnings.append("the release state never reaches the target's plane")
    g_fit = gravity_check(ball, index, fs)
    if g_fit is not None and abs(g_fit - G) > 0.10 * G:
        warnings.append(
            f"the ball's flight implies g = {g_fit:.3f} m/s², more than 10 % from 9.81: check the units (--units), "
            "the frame rate (--rate-hz) or slow-motion video"
        )
    return {"index": index, "time": time_s, "paper": paper, "fit": fit, "finger": finger_state, "outcome": out,
            "g_fit": g_fit, "warnings": warnings}


# --------------------------------------------------------------------------------------------
# One trial, and its files


def finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def deg_list(a):
    return [x if math.isfinite(x) else None for x in np.degrees(a).tolist()]


def estimate_json(s):
    (x, y), (vx, vy) = s["p"], s["v"]
    return {"speed_m_per_s": math.hypot(vx, vy), "angle_deg": math.degrees(math.atan2(vy, vx)), "height_m": y,
            "x_m": x, "velocity_m_per_s": [vx, vy]}


def fmt(x):
    """A number as kinanim writes CSV cells (Rust's Display: shortest round trip, no exponent)."""
    if x != x:
        return ""
    r = repr(float(x))
    if "e" in r:
        return format(Decimal(r), "f")
    return r[:-2] if r.endswith(".0") else r


def analyze_file(path, cutoff_hz):
    """(json bytes, angles CSV bytes, summary row) of one trial."""
    trial = read_trial(path)
    fs = trial["rate"]
    markers = trial["markers"]
    names = list(markers)
    ball_name = next((m for m in names if "".join(ch for ch in m.lower() if ch.isalnum()) == "ball"), None)
    body = [m for m in names if m != ball_name]
    # Gaps are reported, not filled (kinanim's --max-gap 0).
    unfilled = []
    for m in names:
        for s, e in interior_gaps(np.isfinite(markers[m][:, 0])):
            unfilled.append({"marker": m, "first_frame": int(trial["frames"][s]), "last_frame": int(trial["frames"][e - 1]),
                             "frames": int(e - s)})
    # The body markers filtered together (columns of one array), the ball left as it is.
    b, a = winter_butter(cutoff_hz, fs)
    filtered = lowpass(np.concatenate([markers[m] for m in body], axis=1), b, a)
    for k, m in enumerate(body):
        markers[m] = filtered[:, 2 * k:2 * k + 2]
    points = np.stack([markers[m] for m in CHAIN])
    kin = kinematics(points)
    release = analyze_release(markers[ball_name], points, fs, trial["target"]) if ball_name else None
    n = points.shape[1]

    rms = {CHAIN[k]: finite_or_none(e) for k, e in enumerate(kin["rms"])}
    cutoffs = {m: ({"x": None, "y": None} if m == ball_name else {"x": float(cutoff_hz), "y": float(cutoff_hz)}) for m in names}
    report = {
        "file": path,
        "frames": n,
        "sample_rate_hz": fs,
        "source_unit": trial["units"],
        "markers": names,
        "model": "arm5",
        "side": None,
        "chain_labels": CHAIN,
        "plane": {"axes": "x,y", "rule": "planar data, as they are", "h": [1.0, 0.0, 0.0], "v": [0.0, 1.0, 0.0],
                  "normal": [0.0, 0.0, 1.0], "flip_x": False},
        "segments": [
            {"name": SEGMENTS[s], "from": CHAIN[s], "to": CHAIN[s + 1], "length_mean_m": finite_or_none(seg["mean"]),
             "length_sd_m": finite_or_none(seg["sd"]), "angle_deg": deg_list(seg["angle"])}
            for s, seg in enumerate(kin["segments"])
        ],
        "joints": [
            {"name": JOINTS[j], "neutral": CLINICAL[j][0], "flexion_sense": CLINICAL[j][1],
             "alpha_deg": deg_list(jt["alpha"]), "theta_deg": deg_list(jt["theta"]), "flexion_deg": deg_list(jt["flexion"])}
            for j, jt in enumerate(kin["joints"])
        ],
        "root": {
            "marker": CHAIN[0],
            "translation_m": [t if math.isfinite(t[0]) and math.isfinite(t[1]) else None for t in kin["translation"].tolist()],
            "rotation_deg": deg_list(kin["rotation"]),
        },
        "reconstruction_rms_m": dict(sorted(rms.items())),
        "filter": {"mode": "fixed", "convention": "winter", "cutoffs_hz": dict(sorted(cutoffs.items())),
                   "filled_gaps": [], "unfilled_gaps": unfilled},
        "release": None,
        "outcome": None,
        "warnings": trial["warnings"] + kin["warnings"] + (release["warnings"] if release else []),
    }
    if release:
        r = release
        fit = r["fit"]
        report["release"] = {
            "frame": int(trial["frames"][r["index"]]),
            "time_s": trial["start"] + r["time"],
            "frame_time_s": trial["start"] + r["index"] / fs,
            "detection": "ball",
            "method": "fit",
            "g_fit_m_per_s2": r["g_fit"],
            **estimate_json(fit),
            "estimators": {
                "paper": dict(estimate_json(r["paper"]), marker="ball") if r["paper"] else None,
                "fit": dict(estimate_json(fit), g_m_per_s2=fit["g"], gravity="fixed", rms_residual_m=fit["rms"],
                            samples=fit["samples"]),
                "finger": dict(estimate_json(r["finger"]), positions="filtered") if r["finger"] else None,
            },
        }
        if trial["target"]:
            o = r["outcome"]
            report["outcome"] = {
                "miss_m": o["miss"] if o else None,
                "flight_time_s": o["time"] if o else None,
                "g_fit_m_per_s2": r["g_fit"],
                "target": {"x_m": trial["target"][0], "y_m": trial["target"][1], "plane": "vertical"},
            }
    json_bytes = (json.dumps(report, indent=2, ensure_ascii=False) + "\n").encode()

    # The angles CSV: frame, time, per joint α θ flexion, per segment angle, root dx dy rotation.
    cols = [np.degrees(jt[k]) for jt in kin["joints"] for k in ("alpha", "theta", "flexion")]
    cols += [np.degrees(s["angle"]) for s in kin["segments"]]
    cols += [kin["translation"][:, 0], kin["translation"][:, 1], np.degrees(kin["rotation"])]
    table = np.stack(cols, axis=1).tolist()
    head = ",".join(f"{j}_alpha_deg,{j}_theta_deg,{j}_flexion_deg" for j in JOINTS)
    head += "," + ",".join(f"{s}_angle_deg" for s in SEGMENTS)
    lines = [f"# kinanim angles\nframe,time_s,{head},root_dx_m,root_dy_m,root_rotation_deg"]
    for i in range(n):
        lines.append(f"{trial['frames'][i]},{fmt(trial['start'] + i / fs)}," + ",".join(map(fmt, table[i])))
    csv_bytes = ("\n".join(lines) + "\n").encode()

    finite_rms = [e for e in kin["rms"] if math.isfinite(e)]
    row = [quote(path), "ok", str(n), fmt(fs), str(len(names)), fmt(max(finite_rms) if finite_rms else math.nan)]
    if release:
        st = estimate_json(release["fit"])
        row += [str(report["release"]["frame"]), fmt(st["speed_m_per_s"]), fmt(st["angle_deg"]), fmt(st["height_m"]),
                fmt(release["outcome"]["miss"]) if release["outcome"] else ""]
    else:
        row += [""] * 5
    return json_bytes, csv_bytes, ",".join(row) + ",\n"


def quote(s):
    return '"' + s.replace('"', '""') + '"'


# --------------------------------------------------------------------------------------------
# Writing, durably


def fsync_dir(folder):
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse a folder's flush
    finally:
        os.close(fd)


def write_durable(path, data):
    """To a temporary name, flushed to the disk, then renamed over the final name."""
    folder, name = os.path.split(path)
    tmp = os.path.join(folder, f".{name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_all_syncfs(files, folder):
    """kinanim's way: every file written to its temporary name, one syncfs, the renames."""
    import ctypes

    temps = []
    for path, data in files:
        d, name = os.path.split(path)
        tmp = os.path.join(d, f".{name}.tmp{os.getpid()}")
        with open(tmp, "wb") as f:
            f.write(data)
        temps.append(tmp)
    fd = os.open(folder, os.O_RDONLY)
    try:
        if ctypes.CDLL(None, use_errno=True).syncfs(fd) != 0:
            raise OSError(ctypes.get_errno(), "syncfs failed")
    finally:
        os.close(fd)
    for (path, _), tmp in zip(files, temps):
        os.replace(tmp, path)


def trial_files(folder):
    """The folder's .csv trials, sorted, without kinanim's own outputs."""
    out = []
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if name.lower().endswith(".csv") and os.path.isfile(path):
            with open(path, "rb") as f:
                head = f.read(32)
            if not any(head.startswith(f"# kinanim {w}".encode()) for w in ("angles", "summary", "session", "filter")):
                out.append(path)
    return out


def _job(args):
    path, cutoff, out, sync = args
    stem = os.path.splitext(os.path.basename(path))[0]
    try:
        js, csv, row = analyze_file(path, cutoff)
    except (ValueError, KeyError) as e:
        return None, f"{quote(path)},error,,,,,,,,,,{quote(f'{path}: {e}')}\n"
    files = [(os.path.join(out, stem + ".json"), js), (os.path.join(out, stem + ".angles.csv"), csv)]
    if sync == "file":
        for p, data in files:
            write_durable(p, data)
        return None, row
    return files, row


def run(folder, cutoff, out, jobs, sync):
    files = trial_files(folder)
    os.makedirs(out, exist_ok=True)
    tasks = [(f, cutoff, out, sync) for f in files]
    if jobs > 1:
        import multiprocessing

        with multiprocessing.Pool(jobs) as pool:
            results = pool.map(_job, tasks, chunksize=max(1, len(tasks) // (4 * jobs)))
    else:
        results = [_job(t) for t in tasks]
    summary = ("# kinanim summary\nfile,status,frames,sample_rate_hz,markers,worst_reconstruction_rms_m,release_frame,"
               "speed_m_per_s,angle_deg,height_m,miss_m,error\n" + "".join(r for _, r in results)).encode()
    summary_path = os.path.join(out, "session_summary.csv")
    if sync == "file":
        write_durable(summary_path, summary)
    else:
        pending = [f for fs, _ in results if fs for f in fs] + [(summary_path, summary)]
        write_all_syncfs(pending, out)
    fsync_dir(out)
    failed = sum(1 for _, r in results if ",error," in r)
    print(f"wrote {len(files) - failed} trial analyses to {out}" + (f" ({failed} failed)" if failed else ""))
    return 1 if failed else 0


# --------------------------------------------------------------------------------------------
# Checking the peer against kinanim


def compare(peer_dir, kin_dir):
    """The largest |peer − kinanim| per numeric series over every trial both folders hold."""
    names = sorted(f for f in os.listdir(kin_dir) if f.endswith(".json"))
    worst = {}
    mismatched = {}

    def note(key, a, b):
        a = np.array([np.nan if v is None else v for v in np.ravel(a)], dtype=float)
        b = np.array([np.nan if v is None else v for v in np.ravel(b)], dtype=float)
        if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
            mismatched[key] = mismatched.get(key, 0) + 1
            return
        d = float(np.max(np.abs(a - b), initial=0.0, where=~np.isnan(a)))
        worst[key] = max(worst.get(key, 0.0), d)

    missing, csv_same, frame_diff = 0, 0, 0
    for name in names:
        pp = os.path.join(peer_dir, name)
        if not os.path.exists(pp):
            missing += 1
            continue
        with open(pp) as f:
            p = json.load(f)
        with open(os.path.join(kin_dir, name)) as f:
            k = json.load(f)
        for sp, sk in zip(p["segments"], k["segments"]):
            note(f"segment {sk['name']} angle_deg", sp["angle_deg"], sk["angle_deg"])
            note(f"segment {sk['name']} length_mean_m", sp["length_mean_m"], sk["length_mean_m"])
        for jp, jk in zip(p["joints"], k["joints"]):
            for key in ("alpha_deg", "theta_deg", "flexion_deg"):
                note(f"joint {jk['name']} {key}", jp[key], jk[key])
        note("root translation_m", [t or [None, None] for t in p["root"]["translation_m"]],
             [t or [None, None] for t in k["root"]["translation_m"]])
        note("root rotation_deg", p["root"]["rotation_deg"], k["root"]["rotation_deg"])
        note("reconstruction_rms_m", [p["reconstruction_rms_m"][m] for m in CHAIN],
             [k["reconstruction_rms_m"][m] for m in CHAIN])
        rp, rk = p["release"], k["release"]
        if rp and rk:
            if rp["frame"] != rk["frame"]:
                frame_diff += 1
            else:
                for key in ("time_s", "speed_m_per_s", "angle_deg", "height_m", "x_m", "g_fit_m_per_s2"):
                    note(f"release {key}", rp[key], rk[key])
                for est in ("paper", "fit", "finger"):
                    if rp["estimators"][est] and rk["estimators"][est]:
                        for key in ("speed_m_per_s", "angle_deg", "height_m"):
                            note(f"release {est} {key}", rp["estimators"][est][key], rk["estimators"][est][key])
                if p["outcome"] and k["outcome"]:
                    note("outcome miss_m", p["outcome"]["miss_m"], k["outcome"]["miss_m"])
        same_keys = json_shape(p) == json_shape(k)
        if not same_keys:
            mismatched["JSON keys and nesting"] = mismatched.get("JSON keys and nesting", 0) + 1
        stem = name[:-5]
        try:
            with open(os.path.join(peer_dir, stem + ".angles.csv"), "rb") as f1, \
                    open(os.path.join(kin_dir, stem + ".angles.csv"), "rb") as f2:
                csv_same += f1.read() == f2.read()
        except FileNotFoundError:
            pass
    print(f"{len(names)} kinanim trials, {missing} missing from the peer's folder")
    print(f"{'series':40s} max |peer - kinanim|")
    for key in worst:
        unit = "deg" if key.endswith("deg") else ("m" if key.endswith("_m") else "")
        print(f"{key:40s} {worst[key]:.3e} {unit}")
    for key, count in mismatched.items():
        print(f"{key:40s} differs in presence/shape in {count} trial(s)")
    print(f"release frame differs in {frame_diff} trial(s) (those trials' release values are not compared)")
    print(f"angles CSV byte-identical: {csv_same} of {len(names)}")
    summary = [os.path.join(d, "session_summary.csv") for d in (peer_dir, kin_dir)]
    if all(os.path.exists(s) for s in summary):
        with open(summary[0]) as f1, open(summary[1]) as f2:
            a, b = f1.read().splitlines(), f2.read().splitlines()
        print(f"session_summary.csv: {sum(x == y for x, y in zip(a, b))} of {len(b)} lines identical")


def json_shape(x):
    """The keys and nesting of a JSON value (lists by their first element)."""
    if isinstance(x, dict):
        return {k: json_shape(v) for k, v in x.items()}
    if isinstance(x, list):
        return [json_shape(x[0])] if x and isinstance(x[0], (dict, list)) else "list"
    return "value"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", nargs="?", help="folder of trial CSVs")
    ap.add_argument("--filter", type=float, default=6.0, help="Butterworth cutoff, Hz (winter convention)")
    ap.add_argument("--out", help="output folder")
    ap.add_argument("--jobs", type=int, default=1, help="processes (default 1)")
    ap.add_argument("--sync", choices=["file", "fs"], default="file",
                    help="file: fsync each file before its rename (default); fs: one syncfs, as kinanim")
    ap.add_argument("--compare", nargs=2, metavar=("OUT_PEER", "OUT_KINANIM"))
    args = ap.parse_args()
    if args.compare:
        compare(*args.compare)
        return 0
    if not args.folder or not args.out:
        ap.error("give a folder and --out, or --compare OUT_PEER OUT_KINANIM")
    return run(args.folder, args.filter, args.out, args.jobs, args.sync)


if __name__ == "__main__":
    sys.exit(main())
