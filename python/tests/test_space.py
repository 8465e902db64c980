"""3-D trials through filtering, gap filling and the C3D and TRC writers, against scipy and ezc3d.

This file's own generator (numpy, nothing of kinanim's) writes a smooth 3-D arm with noise, its
markers moving in depth as much as across, and one marker hidden for ten frames, as an OpenSim
TRC (tab separated, millimetres, a hidden sample as empty fields). `kinanim export` then writes
it back: every coordinate, z too, as ezc3d reads the C3D; filtered as scipy's
`filtfilt(butter(2, fc))`; its gap filled as scipy's natural cubic spline through the four
samples on either side.
"""

import subprocess

import numpy as np
import pytest

# The program and the KINANIM_REQUIRE_TOOLS rule, found as the other tests find them.
from test_kinanim import REQUIRE, binary  # noqa: F401

NAMES = ["hip", "shoulder", "elbow", "wrist", "finger"]
RATE_HZ = 100.0
FRAMES = 200
GAP = (80, 90)  # elbow hidden on frames 80..89 (0-based)


def arm():
    """(markers, frames, 3) metres: each coordinate a sum of three sinusoids of 0.4–3 Hz with
    random amplitudes and phases around a standing arm, plus 1 mm of white noise; z swings as
    far as x."""
    rng = np.random.default_rng(16)
    t = np.arange(FRAMES) / RATE_HZ
    base = np.array([[0.0, 0.95, 0.2], [0.05, 1.45, 0.22], [0.1, 1.15, 0.3], [0.25, 0.95, 0.35], [0.33, 0.9, 0.36]])
    out = np.empty((len(NAMES), FRAMES, 3))
    for k in range(len(NAMES)):
        for c in range(3):
            f = rng.uniform(0.4, 3.0, 3)
            a = rng.uniform(0.02, 0.12, 3) * (k + 1) / 3
            ph = rng.uniform(0, 2 * np.pi, 3)
            out[k, :, c] = base[k, c] + (a[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None])).sum(0)
    out += rng.normal(0.0, 1e-3, out.shape)
    out[NAMES.index("elbow"), GAP[0] : GAP[1], :] = np.nan
    return out


def write_trc(path, m):
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{RATE_HZ:g}\t{RATE_HZ:g}\t{FRAMES}\t{len(NAMES)}\tmm\t{RATE_HZ:g}\t1\t{FRAMES}",
        "Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in NAMES),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(NAMES) + 1)),
        "",
    ]
    for i in range(FRAMES):
        row = [str(i + 1), repr(i / RATE_HZ)]
        for k in range(len(NAMES)):
            row += ["" if np.isnan(v) else repr(float(v * 1000.0)) for v in m[k, i]]
        lines.append("\t".join(row))
    path.write_text("\n".join(lines) + "\n")


def read_trc(path):
    """A TRC kinanim wrote: (markers, frames, 3) in its unit as metres, NaN for empty fields."""
    rows = path.read_text().splitlines()
    unit = rows[2].split("\t")[4]
    scale = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[unit]
    data = [r.split("\t") for r in rows[5:] if r.strip() and r.split("\t")[0].strip().isdigit()]
    out = np.full((len(NAMES), len(data), 3), np.nan)
    for i, r in enumerate(data):
        vals = r[2:]
        for k in range(len(NAMES)):
            for c in range(3):
                v = vals[3 * k + c] if 3 * k + c < len(vals) else ""
                out[k, i, c] = float(v) * scale if v.strip() else np.nan
    return out


def export(binary, src, out, *args):
    o = subprocess.run(
        [str(binary), "export", str(src), "--format", out.suffix[1:], "--out", str(out), *args],
        capture_output=True,
        text=True,
    )
    assert o.returncode == 0, o.stderr


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    d = tmp_path_factory.mktemp("space")
    m = arm()
    trc = d / "arm3d.trc"
    write_trc(trc, m)
    return d, trc, m


def test_c3d_of_a_3d_trial_is_what_ezc3d_reads(binary, trial):
    ezc3d = pytest.importorskip("ezc3d") if not REQUIRE else __import__("ezc3d")
    d, trc, m = trial
    out = d / "arm3d.c3d"
    export(binary, trc, out)
    c = ezc3d.c3d(str(out))
    labels = c["parameters"]["POINT"]["LABELS"]["value"]
    unit = c["parameters"]["POINT"]["UNITS"]["value"][0].strip()
    scale = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[unit]
    pts = c["data"]["points"][:3]
    residual = c["data"]["meta_points"]["residuals"][0]
    assert pts.shape[2] == FRAMES
    for k, name in enumerate(NAMES):
        j = labels.index(name)
        got = pts[:, j, :].T.astype(np.float64) * scale
        got[residual[j] < 0] = np.nan
        # The C3D holds float32: a relative 6e-8 of coordinates up to 2 m.
        assert np.allclose(got, m[k], rtol=1.2e-7, atol=1e-9, equal_nan=True), name
    assert np.isnan(pts[0, labels.index("elbow"), GAP[0] : GAP[1]]).all() or (
        residual[labels.index("elbow"), GAP[0] : GAP[1]] < 0
    ).all()
    # Depth is kept: z moves by centimetres.
    assert np.nanmax(pts[2]) - np.nanmin(pts[2]) > 50.0 * (1e-3 / scale)


def test_filtering_a_3d_trial_filters_every_axis_as_scipy(binary, trial):
    signal = pytest.importorskip("scipy.signal") if not REQUIRE else __import__("scipy.signal").signal
    d, trc, m = trial
    out = d / "filtered.trc"
    export(binary, trc, out, "--filter", "6", "--filter-convention", "plain")
    got = read_trc(out)
    b, a = signal.butter(2, 6.0 / (RATE_HZ / 2))
    worst = 0.0
    for k, name in enumerate(NAMES):
        if name == "elbow":
            continue  # two runs around its gap, each filtered alone
        for c in range(3):
            want = signal.filtfilt(b, a, m[k, :, c])
            worst = max(worst, np.abs(got[k, :, c] - want).max())
    # The TRC holds nine decimals of metres: half a nanometre of rounding.
    assert worst < 1e-8, worst


def test_a_gap_in_a_3d_trial_is_filled_on_every_axis_as_a_natural_spline(binary, trial):
    interpolate = pytest.importorskip("scipy.interpolate") if not REQUIRE else __import__("scipy.interpolate").interpolate
    d, trc, m = trial
    out = d / "filled.trc"
    export(binary, trc, out, "--max-gap", "12")
    got = read_trc(out)
    k = NAMES.index("elbow")
    knots = list(range(GAP[0] - 4, GAP[0])) + list(range(GAP[1], GAP[1] + 4))
    inside = np.arange(GAP[0], GAP[1])
    for c in range(3):
        s = interpolate.CubicSpline(knots, m[k, knots, c], bc_type="natural")
        # Nine decimals of metres.
        assert np.abs(got[k, inside, c] - s(inside)).max() < 1e-8, "xyz"[c]
