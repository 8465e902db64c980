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
