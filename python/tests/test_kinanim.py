"""kinanim from Python against the program and against ezc3d.

Every field of `kinanim.analyze` equals the command's `analyze --json`, bit for bit, on the
built-in session and on the real files of ../shared/data; `kinanim.read` gives what ezc3d reads
from the C3D files (in metres); bad input raises `kinanim.InputError` naming the file.

The program is found as $KINANIM_BIN, else target/{debug,release}/kinanim above this file; the
shared data as $KINANIM_SHARED, else a `shared` folder beside the checkout. Missing ones skip,
or fail under KINANIM_REQUIRE_TOOLS=1 (as in .ci/run).
"""

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import kinanim

HERE = Path(__file__).resolve()
REQUIRE = os.environ.get("KINANIM_REQUIRE_TOOLS") == "1"


def _missing(why):
    if REQUIRE:
        pytest.fail(f"{why}, and KINANIM_REQUIRE_TOOLS=1")
    pytest.skip(why)


def _binary():
    if os.environ.get("KINANIM_BIN"):
        return Path(os.environ["KINANIM_BIN"])
    for d in HERE.parents:
        for profile in ("debug", "release"):
            p = d / "target" / profile / "kinanim"
            if p.is_file():
                return p
    return None


def _shared():
    if os.environ.get("KINANIM_SHARED"):
        return Path(os.environ["KINANIM_SHARED"])
    for d in HERE.parents:
        for cand in (d / "shared", d.parent / "shared"):
            if (cand / "data").is_dir() and (cand / "reference").is_dir():
                return cand
    return None


@pytest.fixture(scope="session")
def binary():
    b = _binary()
    if b is None:
        _missing("the kinanim program is not built (cargo build)")
    return b


@pytest.fixture(scope="session")
def shared():
    s = _shared()
    if s is None:
        _missing("shared data folder not found (set KINANIM_SHARED)")
    return s


def cli_json(binary, *args):
    o = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
    assert o.returncode == 0, o.stderr
    return json.loads(o.stdout)


def same(py, cli, where="$"):
    """Equal to the last bit: floats compared exactly, arrays against lists with NaN for null."""
    if isinstance(py, np.ndarray) and py.ndim == 2:
        # One vector per frame: a null frame is a row of NaN.
        assert isinstance(cli, list) and len(cli) == len(py), f"{where}: {len(py)} rows against {cli!r:.80}"
        for k, (row, b) in enumerate(zip(py, cli)):
            same(row, [None] * len(row) if b is None else b, f"{where}[{k}]")
    elif isinstance(py, np.ndarray):
        assert isinstance(cli, list) and len(cli) == len(py), f"{where}: {len(py)} values against {cli!r:.80}"
        for k, (a, b) in enumerate(zip(py.tolist(), cli)):
            if b is None:
                assert math.isnan(a), f"{where}[{k}]: {a} where the CLI has null"
            else:
                assert a == b, f"{where}[{k}]: {a!r} != {b!r}"
    elif isinstance(py, dict):
        assert isinstance(cli, dict) and py.keys() == cli.keys(), f"{where}: keys {sorted(py)} vs {sorted(cli)}"
        for k in py:
            same(py[k], cli[k], f"{where}.{k}")
    elif isinstance(py, list):
        assert isinstance(cli, list) and len(py) == len(cli), f"{where}: lengths"
        for k, (a, b) in enumerate(zip(py, cli)):
            same(a, b, f"{where}[{k}]")
    else:
        assert type(py) is type(cli) and py == cli, f"{where}: {py!r} != {cli!r}"


@pytest.fixture(scope="session")
def session(tmp_path_factory, binary):
    d = tmp_path_factory.mktemp("session")
    o = subprocess.run([str(binary), "synth", "--trials", "10", "--out", str(d)], capture_output=True, text=True)
    assert o.returncode == 0, o.stderr
    return d


LEG = 'name = "leg"\nchain = ["{}", "{}", "{}", "{}"]\nsegments = ["thigh", "shank", "foot"]\n'


def real_cases(shared, tmp):
    """(file, keyword arguments, the same as command-line options) on the real data."""
    models = {
        "bmc": LEG.format("RASI", "RKNE_1", "RANK_1", "RTOE"),
        "generic": LEG.format("asi", "kne", "ank", "toe"),
        "winter": LEG.format("right hip", "right knee", "right ankle", "right mt5"),
        "opensim": LEG.format("R.ASIS", "R.Knee.Lat", "R.Ankle.Lat", "R.Toe.Tip"),
    }
    paths = {}
    for k, text in models.items():
        paths[k] = tmp / f"{k}.toml"
        paths[k].write_text(text)
    d = shared / "data"
    return [
        (d / "c3d" / "BMClab_Gait.c3d", {"model": str(paths["bmc"]), "filter": "auto", "max_gap": 5}),
        (d / "c3d" / "c3dorg_sample_03_gait-raw.c3d", {"model": str(paths["generic"]), "side": "right", "max_gap": 5}),
        (d / "c3d" / "c3dorg_sample_03_gait-raw.c3d", {"model": str(paths["generic"]), "side": "left"}),
        (d / "text" / "WinterTableA1.txt", {"model": str(paths["winter"]), "filter": "gcv"}),
        (d / "text" / "balltoss_tracker.txt", {"model": "ball"}),
        (d / "trc" / "opensim-models_Gait2354_subject01_walk1.trc", {"model": str(paths["opensim"])}),
    ]


def options(kw):
    out = []
    for k, v in kw.items():
        out += [f"--{k.replace('_', '-')}", str(v)]
    return out


def test_analyze_equals_the_command_on_the_built_in_session(binary, session):
    for f in sorted(session.glob("trial_*.csv"))[:5]:
        for kw in ({}, {"filter": "auto", "max_gap": 5}, {"filter": "gcv", "release_method": "paper"}):
            same(kinanim.analyze(f, **kw), cli_json(binary, "analyze", "--json", *options(kw), f))
    # A Trial object analyses as its file does.
    f = sorted(session.glob("trial_*.csv"))[0]
    same(kinanim.analyze(kinanim.read(f), filter="auto"), cli_json(binary, "analyze", "--json", "--filter", "auto", f))


def test_analyze_equals_the_command_on_real_files(binary, shared, tmp_path):
    ran = 0
    for path, kw in real_cases(shared, tmp_path):
        try:
            py = kinanim.analyze(path, **kw)
        except kinanim.InputError as e:
            # A model that does not fit the file fails the command the same way.
            o = subprocess.run([str(binary), "analyze", "--json", *options(kw), str(path)], capture_output=True, text=True)
            assert o.returncode == 2 and path.name in str(e), (str(e), o.stderr)
            continue
        same(py, cli_json(binary, "analyze", "--json", *options(kw), path))
        ran += 1
    assert ran >= 3, ran


def test_read_gives_what_ezc3d_reads(shared):
    ezc3d = pytest.importorskip("ezc3d") if not REQUIRE else __import__("ezc3d")
    for name in ["BMClab_Gait.c3d", "c3dorg_sample_01_Eb015pi.c3d", "c3dorg_sample_03_gait-raw.c3d"]:
        path = shared / "data" / "c3d" / name
        t = kinanim.read(path)
        c = ezc3d.c3d(str(path))
        pts = c["data"]["points"][:3]  # (3, points, frames), the file's unit
        residual = c["data"]["meta_points"]["residuals"][0]
        scale = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[t.units]
        assert t.n_frames == pts.shape[2] and t.sample_rate_hz == pytest.approx(c["parameters"]["POINT"]["RATE"]["value"][0])
        for k, m in enumerate(t.markers):
            p = t.positions(m)
            want = (pts[:, k, :].T * scale).astype(np.float64)
            want[residual[k] < 0] = np.nan
            # ezc3d holds float32 for integer files scaled by POINT:SCALE; kinanim scales in
            # float64: a relative 1e-7 (float32's) of the coordinates.
            ok = np.isclose(p, want, rtol=2e-7, atol=1e-9, equal_nan=True)
            assert ok.all(), f"{name} {m}: {np.argwhere(~ok)[:3]}"
        assert t.positions(t.markers[0]).dtype == np.float64 and t.positions(t.markers[0]).shape == (t.n_frames, 3)


def test_series_are_arrays_and_the_rest_plain(session):
    f = sorted(session.glob("trial_*.csv"))[0]
    a = kinanim.analyze(f)
    n = a["frames"]
    assert isinstance(a["joints"][0]["alpha_deg"], np.ndarray) and a["joints"][0]["alpha_deg"].shape == (n,)
    assert isinstance(a["root"]["translation_m"], np.ndarray) and a["root"]["translation_m"].shape[0] == n
    # Not a series: stays a list, so comparing it is plain Python.
    assert isinstance(a["plane"]["normal"], list)


def test_bad_input_raises_with_the_file_named(tmp_path):
    bad = tmp_path / "broken.csv"
    bad.write_text("frame,hip_x,hip_y\n1,0.1,abc\n")
    with pytest.raises(kinanim.InputError) as e:
        kinanim.read(bad)
    assert "broken.csv" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(kinanim.InputError, match="nope.toml"):
        kinanim.analyze(bad, model=str(tmp_path / "nope.toml"))
    with pytest.raises(kinanim.InputError, match="filter"):
        kinanim.analyze(bad, filter="sometimes")
    with pytest.raises(kinanim.InputError, match="target"):
        kinanim.analyze(bad, target=(float("nan"), 1.0))


def test_coord_equals_the_command(binary, session):
    kw = dict(block=5, permutations=200, bootstrap=0)
    py = kinanim.coord(session, **kw)
    cli = cli_json(binary, "coord", "--json", "--block", "5", "--permutations", "200", "--bootstrap", "0", session)
    assert py == cli


def test_write_round_trips_and_never_overwrites_its_input(session, tmp_path):
    t = kinanim.read(sorted(session.glob("trial_*.csv"))[0])
    out = tmp_path / "t.c3d"
    kinanim.write(t, out)
    back = kinanim.read(out)
    assert back.markers == t.markers
    for m in t.markers:
        # C3D stores float32: 1e-7 relative.
        assert np.allclose(back.positions(m), t.positions(m), rtol=1e-6, atol=1e-7, equal_nan=True)
    with pytest.raises(kinanim.InputError):
        kinanim.write(t, t.path)


def test_writing_a_z_up_trial_to_trc_warns(shared, tmp_path):
    """Regression: Python's write to TRC (read back as Y up, as OpenSim does) lost a Z-up C3D's
    up axis silently, where `kinanim convert` warned."""
    t = kinanim.read(shared / "data" / "c3d" / "BMClab_Gait.c3d")
    with pytest.warns(UserWarning, match="up axis is \\+z"):
        kinanim.write(t, tmp_path / "gait.trc")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kinanim.write(t, tmp_path / "gait.c3d")  # a C3D keeps its up axis: no warning


def test_to_pandas(session):
    pd = pytest.importorskip("pandas")
    t = kinanim.read(sorted(session.glob("trial_*.csv"))[0])
    df = t.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == t.n_frames
    assert np.array_equal(df[f"{t.markers[0]}_x"].to_numpy(), t.positions(t.markers[0])[:, 0], equal_nan=True)
