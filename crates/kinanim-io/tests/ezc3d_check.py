#!/usr/bin/env python3
"""Reads C3D files written by kinanim with ezc3d and compares them with what was meant.

Usage: ezc3d_check.py EXPECTED.json

EXPECTED.json is a list of objects, one per file:
  file    path of the C3D file
  labels  point labels, in order (POINT:LABELS, LABELS2, ...)
  rate    point rate, Hz
  frames  number of frames
  unit    POINT:UNITS ("mm", "cm" or "m")
  points  per label, per frame: [x, y, z] in the file's unit, or null where missing
  analog  null, or {labels, units, rate, channels: per channel, the samples}

ezc3d gives points as an array (4, n_points, n_frames), NaN where the residual word is
negative; residuals as data.meta_points.residuals (1, n_points, n_frames), -1 where missing;
analogs as (1, n_channels, n_frames * samples per frame).

Numbers are float32 in the file: a value matches when within 1e-7 relative (2^-24 rounding
plus the conversion to the file's unit). Prints one line per file ("ok NAME: ..." or
"FAIL NAME: ...") and exits 1 if any file does not match.
"""

import json
import os
import sys

import ezc3d
import numpy as np

REL = 1e-7


def continued(group, name):
    """GROUP:NAME, NAME2, NAME3 ... concatenated (how C3D holds more than 255 values)."""
    out = []
    k = 1
    while True:
        key = name if k == 1 else f"{name}{k}"
        if key not in group:
            return out
        out.extend(list(group[key]["value"]))
        k += 1


def first(group, name):
    return group[name]["value"][0]


def close(a, b):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.abs(a - b) <= REL * np.maximum(np.abs(a), np.abs(b))


def check(case):
    problems = []
    name = os.path.basename(case["file"])
    c = ezc3d.c3d(case["file"])
    point = c["parameters"]["POINT"]
    labels = [str(s) for s in continued(point, "LABELS")]
    if labels != case["labels"]:
        problems.append(f"labels {labels[:5]}... vs {case['labels'][:5]}...")
    rate = float(first(point, "RATE"))
    if not close(rate, case["rate"]):
        problems.append(f"POINT:RATE {rate} vs {case['rate']}")
    units = [str(s) for s in point["UNITS"]["value"]]
    if units != [case["unit"]]:
        problems.append(f"POINT:UNITS {units} vs {case['unit']}")

    pts = c["data"]["points"]
    residuals = c["data"]["meta_points"]["residuals"]
    n_points, n_frames = len(case["labels"]), case["frames"]
    if pts.shape != (4, n_points, n_frames):
        problems.append(f"points shape {pts.shape} vs (4, {n_points}, {n_frames})")
        return name, problems, ""
    if n_points and residuals.shape != (1, n_points, n_frames):
        problems.append(f"residuals shape {residuals.shape} vs (1, {n_points}, {n_frames})")
        return name, problems, ""

    missing = 0
    bad = 0
    for i, frames in enumerate(case["points"]):
        want = np.array([[np.nan] * 3 if p is None else p for p in frames], dtype=float).reshape(n_frames, 3)
        got = pts[:3, i, :].T
        gone = np.isnan(want[:, 0])
        missing += int(gone.sum())
        # Missing: NaN in every coordinate and a negative residual.
        wrong = gone & ~(np.isnan(got).all(axis=1) & (residuals[0, i, :] < 0))
        # Present: within float32 precision, residual 0.
        ok = close(want, got).all(axis=1) & (residuals[0, i, :] >= 0)
        wrong |= ~gone & ~ok
        if wrong.any():
            f = int(np.argmax(wrong))
            if bad < 5:
                problems.append(
                    f"{case['labels'][i]} frame {f}: {got[f].tolist()} (residual {residuals[0, i, f]}) "
                    f"vs {want[f].tolist()}"
                )
            bad += int(wrong.sum())
    if bad:
        problems.append(f"{bad} samples differ")

    analogs = c["data"]["analogs"]
    analog_group = c["parameters"]["ANALOG"]
    used = int(first(analog_group, "USED"))
    a = case["analog"]
    n_channels = 0
    if a is None:
        if used != 0 or analogs.size != 0:
            problems.append(f"ANALOG:USED {used}, analogs {analogs.shape}; expected none")
    else:
        n_channels = len(a["channels"])
        want = np.array(a["channels"], dtype=float)
        if used != n_channels:
            problems.append(f"ANALOG:USED {used} vs {n_channels}")
        got_labels = [str(s) for s in continued(analog_group, "LABELS")]
        if got_labels != a["labels"]:
            problems.append(f"ANALOG:LABELS {got_labels} vs {a['labels']}")
        got_units = [str(s) for s in continued(analog_group, "UNITS")]
        if got_units != a["units"]:
            problems.append(f"ANALOG:UNITS {got_units} vs {a['units']}")
        arate = float(first(analog_group, "RATE"))
        if not close(arate, a["rate"]):
            problems.append(f"ANALOG:RATE {arate} vs {a['rate']}")
        if analogs.shape != (1,) + want.shape:
            problems.append(f"analogs shape {analogs.shape} vs (1, {want.shape})")
        else:
            diff = ~close(want, analogs[0])
            if diff.any():
                ch, s = np.unravel_index(int(np.argmax(diff)), diff.shape)
                problems.append(
                    f"{int(diff.sum())} analog samples differ, first channel {ch} sample {s}: "
                    f"{analogs[0, ch, s]} vs {want[ch, s]}"
                )
    summary = (
        f"{n_points} points x {n_frames} frames at {rate:g} Hz in {units[0] if units else '?'}, "
        f"{missing} missing, {n_channels} analog channels"
    )
    return name, problems, summary


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        cases = json.load(f)
    print(f"ezc3d {getattr(ezc3d, '__version__', '?')}")
    failed = 0
    for case in cases:
        try:
            name, problems, summary = check(case)
        except Exception as e:  # ezc3d refusing the file is a failure, not a crash
            name, problems, summary = os.path.basename(case["file"]), [f"ezc3d: {type(e).__name__}: {e}"], ""
        if problems:
            failed += 1
            print(f"FAIL {name}: " + "; ".join(problems))
        else:
            print(f"ok {name}: {summary}")
    print(f"{len(cases) - failed} of {len(cases)} files match")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
