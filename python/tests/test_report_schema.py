"""The report's embedded data against its documented schema (report.schema.json beside
report.rs), validated by the jsonschema package, on a throwing session and on a gait trial."""

import json
import subprocess
from pathlib import Path

import pytest

from test_kinanim import LEG, REQUIRE, binary, session, shared  # noqa: F401  (fixtures)

SCHEMA = Path(__file__).resolve().parents[2] / "crates" / "kinanim-render" / "src" / "report.schema.json"


def _validator():
    try:
        import jsonschema
    except ImportError:
        if REQUIRE:
            pytest.fail("jsonschema is not installed, and KINANIM_REQUIRE_TOOLS=1")
        pytest.skip("jsonschema is not installed")
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def embedded(html: str):
    start = html.index('<script type="application/json" id="kinanim-data">') + len(
        '<script type="application/json" id="kinanim-data">'
    )
    return json.loads(html[start : html.index("</script>", start)])


def report(binary, tmp_path, *args):
    out = tmp_path / f"r{len(list(tmp_path.iterdir()))}.html"
    o = subprocess.run([str(binary), "report", "--out", str(out), *map(str, args)], capture_output=True, text=True)
    assert o.returncode == 0, o.stderr
    return embedded(out.read_text())


def test_report_data_follow_the_schema(binary, session, shared, tmp_path):
    v = _validator()
    throws = report(binary, tmp_path, "--permutations", "50", session)
    errors = sorted(v.iter_errors(throws), key=str)
    assert not errors, errors[:3]
    assert throws["trials"][0]["release"] is not None
    leg = tmp_path / "leg.toml"
    leg.write_text(LEG.format("right hip", "right knee", "right ankle", "right mt5"))
    gait = report(binary, tmp_path, "--model", leg, shared / "data" / "text" / "WinterTableA1.txt")
    assert not list(v.iter_errors(gait))
    assert gait["target"] is None and gait["trials"][0]["release"] is None
    # The schema can fail: a key report.js would not know, a colour that is not #rrggbb.
    throws["trials"][0]["extra"] = 1
    assert list(v.iter_errors(throws))
    del throws["trials"][0]["extra"]
    throws["trials"][0]["colour"] = "blue"
    assert list(v.iter_errors(throws))


def test_a_report_with_a_video_follows_the_schema(binary, tmp_path):
    """`report --video`: the trial's frames (JPEG data URIs), one per trial frame, placed by the
    calibration, as the schema says."""
    import math
    import shutil

    v = _validator()
    ffmpeg = shutil.which("ffmpeg")
    if not ffmpeg:
        if REQUIRE:
            pytest.fail("ffmpeg is not installed, and KINANIM_REQUIRE_TOOLS=1")
        pytest.skip("ffmpeg is not installed")
    video = tmp_path / "clip.mp4"
    subprocess.run(
        [ffmpeg, "-hide_banner", "-loglevel", "error", "-f", "lavfi", "-i", "testsrc=size=320x240:rate=30",
         "-frames:v", "24", "-pix_fmt", "yuv420p", str(video)],
        check=True,
    )
    # An arm swinging in the frame's plane, lab metres, frames numbered from 0 as `track` does.
    names = ["hip", "shoulder", "elbow", "wrist", "finger"]
    lines = ["# kinanim units=m sample_rate_hz=30", "frame,time_s," + ",".join(f"{n}_x,{n}_y" for n in names)]
    for f in range(24):
        a = -1.2 + 0.08 * f
        pts = [(0.0, 0.9), (0.0, 1.4)]
        for length in (0.3, 0.25, 0.08):
            x, y = pts[-1]
            pts.append((x + length * math.sin(a), y - length * math.cos(a)))
        lines.append(f"{f},{f / 30}," + ",".join(f"{x:.6f},{y:.6f}" for x, y in pts))
    trial = tmp_path / "clip.csv"
    trial.write_text("\n".join(lines) + "\n")
    data = report(binary, tmp_path, "--video", video, "--scale", "100", "--origin", "60,200", trial)
    errors = sorted(v.iter_errors(data), key=str)
    assert not errors, errors[:3]
    shown = data["trials"][0]["video"]
    assert shown["source"] == "clip.mp4"
    assert len(shown["frames"]) == 24 and all(f.startswith("data:image/jpeg;base64,") for f in shown["frames"])
    # The frame's corners through the calibration: u −0.5 … 319.5, v 239.5 … −0.5.
    assert shown["min_m"] == [-0.605, -0.395] and shown["max_m"] == [2.595, 2.005]
    # The schema can fail: a frame that is not a JPEG.
    shown["frames"][0] = "data:image/png;base64,AAAA"
    assert list(v.iter_errors(data))
