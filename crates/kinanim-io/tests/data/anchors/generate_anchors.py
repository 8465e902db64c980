#!/usr/bin/env python3
"""Regenerate the Kinovea / Tracker anchor fixtures and expected.json.

Every movement is defined analytically below (world coordinates in the file's
own unit, time in seconds).  The writers reproduce, byte for byte as far as the
source allows, what the exporters in Kinovea (C#, .NET Framework 4.8) and
Tracker (Java) write.  See README.md for the source citations.

Run:  python3 generate_anchors.py      (writes next to this script)
"""
import json
import math
import os
import struct
import uuid
from decimal import Decimal, ROUND_HALF_EVEN, ROUND_HALF_UP

HERE = os.path.dirname(os.path.abspath(__file__))
EXPECTED = {}


# ---------------------------------------------------------------- formatting
def f32(x):
    """Round a Python float to IEEE single precision (C# float)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _check_not_near_tie(d, q):
    """Refuse values whose rounding at quantum q is ambiguous (near .5)."""
    frac = (d / q) % 1
    if Decimal("0.4999") < frac < Decimal("0.5001"):
        raise ValueError(f"near-tie value {d} at quantum {q}")


def net_single_g(x, dec="."):
    """.NET Framework Single.ToString() / "{0}" on a float: 'G' with 7 digits."""
    v = f32(x)
    if v == 0:
        return "0"
    d = Decimal(v)
    e = d.adjusted()
    q = Decimal(1).scaleb(e - 6)
    _check_not_near_tie(abs(d), q)
    r = d.quantize(q, rounding=ROUND_HALF_EVEN)
    e = r.adjusted()
    if not (-5 <= e < 7):
        raise ValueError(f"value {v} would be printed in scientific notation")
    s = format(r, "f")
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return s.replace(".", dec)


def net_single_fixed2(x, dec="."):
    """.NET Framework float.ToString("0.00"): 7 significant digits first,
    then rounded half away from zero to 2 decimals (NumberToStringFormat)."""
    v = f32(x)
    d = Decimal(v)
    if d != 0:
        e = d.adjusted()
        q = Decimal(1).scaleb(e - 6)
        _check_not_near_tie(abs(d), q)
        d = d.quantize(q, rounding=ROUND_HALF_EVEN)
    _check_not_near_tie(abs(d), Decimal("0.01"))
    r = d.quantize(Decimal("0.01"), rounding=ROUND_HALF_UP)
    if r == 0 and d < 0:
        raise ValueError("negative zero output avoided")
    return format(r, "f").replace(".", dec)


def net_double_g(x):
    """.NET Framework double "{0}" (G15)."""
    d = Decimal(x)
    if d == 0:
        return "0"
    e = d.adjusted()
    r = d.quantize(Decimal(1).scaleb(e - 14), rounding=ROUND_HALF_EVEN)
    s = format(r, "f")
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return s


def java_sci(x, ndec, dec="."):
    """java.text.DecimalFormat with pattern "0.<ndec zeros>E0" (HALF_EVEN)."""
    if x == 0:
        return "0" + dec + "0" * ndec + "E0"
    d = Decimal(x)
    sign = "-" if d < 0 else ""
    d = abs(d)
    e = d.adjusted()
    m = d.scaleb(-e)
    q = Decimal(1).scaleb(-ndec)
    _check_not_near_tie(m, q)
    m = m.quantize(q, rounding=ROUND_HALF_EVEN)
    if m >= 10:
        m = (m / 10).quantize(q, rounding=ROUND_HALF_EVEN)
        e += 1
    return f"{sign}{format(m, 'f').replace('.', dec)}E{e}"


def gid(name):
    return str(uuid.uuid5(uuid.NAMESPACE_URL, "kinanim-anchor/" + name))


def write(name, text, newline, bom=False):
    data = text.replace("\n", newline).encode("utf-8")
    if bom:
        data = b"\xef\xbb\xbf" + data
    with open(os.path.join(HERE, name), "wb") as fh:
        fh.write(data)


def r9(x):
    return float(f"{x:.9f}")


def sample(marker, row, t, x_unit, y_unit, to_m):
    return {
        "marker": marker,
        "row": row,
        "time_s": r9(t),
        "x_m": r9(x_unit * to_m),
        "y_m": r9(y_unit * to_m),
    }


# ============================================================ Kinovea CSV
def kinovea_traj_csv(fname, tracks, fps, origin_frame, listsep, dec, note):
    """Kinovea 2023.1+ File > Export to spreadsheet > CSV trajectories
    (ExporterCSVTrajectory.Export).  Time preference = default ClassicTime,
    so GetNumericalTime() returns seconds."""
    interval_ms = 1000.0 / fps                      # BaselineFrameInterval
    q = lambda s: '"' + s.replace('"', '""') + '"'  # CSVHelper.WriteCell(string)

    def numtime(f):
        # Metadata.GetNumericalTime (2023.1 - 2025.1.1): frames * BaselineFrameInterval
        # / HighSpeedFactor, then "time = Math.Round(milliseconds) / 1000.0" for the
        # default ClassicTime format; returned as float.  (2025.2 drops the rounding.)
        ms = f32(float(f - origin_frame)) * interval_ms / 1.0  # HighSpeedFactor = 1
        ms_r = round(ms)                                       # banker's, like Math.Round
        assert abs(ms - math.floor(ms) - 0.5) > 1e-6
        return f32(ms_r / 1000.0)

    # Columns are ordered by the first timestamp of each track.
    tracks = sorted(tracks, key=lambda tr: tr["frames"][0])
    header = [q("Time")]
    for tr in tracks:
        header += [q(tr["name"] + "/0/X"), q(tr["name"] + "/0/Y")]
    rows = {}
    ncol = 1 + 2 * len(tracks)
    for ci, tr in enumerate(tracks):
        for f in tr["frames"]:
            key = numtime(f)
            if key not in rows:
                rows[key] = [key] + [None] * (ncol - 1)
            t = (f - origin_frame) / fps
            x, y = tr["fn"](t)
            rows[key][1 + 2 * ci] = x
            rows[key][2 + 2 * ci] = y
    lines = [listsep.join(header)]
    for key in sorted(rows):
        cells = []
        for v in rows[key]:
            cells.append("" if v is None else q(net_single_g(v, dec)))
        lines.append(listsep.join(cells))
    write(fname, "\n".join(lines) + "\n", "\r\n")

    frames = sorted({f for tr in tracks for f in tr["frames"]})
    row_of = {f: i for i, f in enumerate(frames)}
    samples, missing = [], []
    for tr in tracks:
        for f in tr["sample_frames"]:
            t = (f - origin_frame) / fps
            x, y = tr["fn"](t)
            smp = sample(tr["name"], row_of[f], t, x, y, 0.01)
            smp["time_in_file_s"] = float(net_single_g(numtime(f)))
            samples.append(smp)
        miss = [row_of[f] for f in frames if f not in tr["frames"]]
        missing.append({"marker": tr["name"], "rows": miss})
    EXPECTED[fname] = {
        "format": "kinovea-csv-trajectories",
        "producer": "Kinovea 2023.1 - 2025.x, File > Export to spreadsheet > CSV (trajectories)",
        "list_separator": listsep,
        "decimal_separator": dec,
        "quoted_cells": True,
        "line_ending": "CRLF",
        "markers": [tr["name"] for tr in tracks],
        "columns_per_marker": ["X", "Y"],
        "n_frames": len(frames),
        "first_time_s": r9((frames[0] - origin_frame) / fps),
        "last_time_s": r9((frames[-1] - origin_frame) / fps),
        "sample_rate_hz": fps,
        "time_unit": "s (header says only \"Time\"; seconds because the Kinovea time-format preference was the default)",
        "time_resolution_note": "Kinovea 2023.1-2025.1 rounds the time to whole milliseconds before dividing by 1000 (e.g. 1/30 s is written 0.033). Derive the rate from the median step or from the first/last time and the row count; tolerance 0.0005 s on times.",
        "length_unit": "cm",
        "length_unit_in_file": False,
        "length_unit_note": "The CSV carries no unit. The fixture was generated with a centimetre calibration; a reader must take the unit from the user (or the KVA).",
        "samples": samples,
        "missing": missing,
        "tolerance_m": 1e-6,
        "tolerance_time_s": 0.0005,
        "note": note,
    }


def kinovea_dialog_csv(fname, header0, series, fps, listsep, dec, kind, unit_to_si,
                       unit_name, note):
    """Kinovea kinematics dialogs (FormAngularAnalysis / FormMultiTrajectoryAnalysis
    GetCSV): time = Math.Round(ms) (absolute time model), one column per series,
    every cell through CSVHelper.WriteCell((float)v, nfi)."""
    q = lambda s: '"' + s.replace('"', '""') + '"'
    ts_per_s = 512 * fps  # AverageTimeStampsPerSecond; 512 timestamps per frame

    def ms_of(f):
        ts = 512 * f
        seconds = ts / ts_per_s
        ms = (seconds * 1000) / 1.0
        r = round(ms)  # Python round is half-even like Math.Round
        assert abs(ms - math.floor(ms) - 0.5) > 1e-6
        return float(r)

    lines = [listsep.join([q(header0)] + [q(s["name"]) for s in series])]
    rows = {}
    for i, s in enumerate(series):
        for f in s["frames"]:
            key = ms_of(f)
            rows.setdefault(key, [key] + [None] * len(series))
            rows[key][1 + i] = s["fn"](f / fps)
    for key in sorted(rows):
        lines.append(listsep.join("" if v is None else q(net_single_g(v, dec))
                                  for v in rows[key]))
    write(fname, "\n".join(lines) + "\n", "\r\n")

    frames = sorted({f for s in series for f in s["frames"]})
    row_of = {f: i for i, f in enumerate(frames)}
    samples, missing = [], []
    for s in series:
        for f in s["sample_frames"]:
            v = s["fn"](f / fps)
            entry = {"marker": s["name"], "row": row_of[f],
                     "time_s": r9(f / fps),
                     "time_in_file_ms": ms_of(f)}
            if kind == "angle":
                entry["value_deg"] = r9(v)
                entry["value_rad"] = r9(math.radians(v))
            else:
                entry["x_m"] = r9(v * unit_to_si)
            samples.append(entry)
        missing.append({"marker": s["name"],
                        "rows": [row_of[f] for f in frames if f not in s["frames"]]})
    EXPECTED[fname] = {
        "format": "kinovea-csv-" + ("angular-kinematics" if kind == "angle" else "linear-kinematics"),
        "producer": "Kinovea 2023.1 - 2025.x, Tools > %s > Export data > Save to file"
                    % ("Angular kinematics" if kind == "angle" else "Linear kinematics"),
        "list_separator": listsep,
        "decimal_separator": dec,
        "quoted_cells": True,
        "line_ending": "CRLF",
        "markers": [s["name"] for s in series],
        "quantity": ("angle (Angular kinematics > Angle), degrees" if kind == "angle"
                     else "Horizontal position (Linear kinematics > Horizontal position), " + unit_name),
        "n_frames": len(frames),
        "first_time_s": r9(frames[0] / fps),
        "last_time_s": r9(frames[-1] / fps),
        "sample_rate_hz": fps,
        "time_unit": "ms, rounded to the nearest integer millisecond by the exporter",
        "time_resolution_note": "Times are rounded to whole ms, so a reader deriving the rate from consecutive rows sees 33/34 ms steps; 30 Hz is the true rate.",
        "length_unit": None if kind == "angle" else unit_name,
        "length_unit_in_file": False,
        "samples": samples,
        "missing": missing,
        "tolerance": {"time_s": 0.0005, "value": 1e-4 if kind == "angle" else 1e-6},
        "note": note,
    }


# ============================================================ Kinovea KVA
def kva_2024(fname):
    """Kinovea 2024.1 MetadataSerializer.WriteXml (FormatVersion 2.0)."""
    fps, tpf = 30, 512
    img_w, img_h = 1280, 720
    A = (340.0, 610.0)          # calibration line start (image px)
    B = (940.0, 610.0)          # end: 600 px
    length_cm = 200.0              # the line is a 2 m reference on the floor
    s = length_cm / (B[0] - A[0])  # cm per px

    def to_px(X, Y):
        return A[0] + X / s, A[1] - Y / s

    tracks = [
        dict(name="Hip", frames=list(range(0, 20)), color="255;100;149;237",
             fn=lambda t: (40.0 + 150.0 * t, 95.0 + 4.0 * math.sin(2 * math.pi * 1.5 * t)),
             sample_frames=[0, 12]),
        dict(name="Ankle", frames=list(range(3, 20)), color="255;178;34;34",
             fn=lambda t: (30.0 + 200.0 * t, 10.0 + 30.0 * t - 50.0 * t * t),
             sample_frames=[3, 19]),
    ]
    last_ts = 19 * tpf
    L = []
    a = L.append
    a('<?xml version="1.0" encoding="utf-8"?>')
    a("<KinoveaVideoAnalysis>")
    a("  <FormatVersion>2.0</FormatVersion>")
    a("  <Producer>Kinovea.2024.1</Producer>")
    a("  <OriginalFilename>walk_side_2024</OriginalFilename>")
    a("  <FullPath>C:\\Users\\lab\\Videos\\walk_side_2024.mp4</FullPath>")
    a(f"  <ImageSize>{img_w};{img_h}</ImageSize>")
    a("  <Aspect>Auto</Aspect>")
    a("  <Rotation>Rotate0</Rotation>")
    a("  <Mirror>false</Mirror>")
    a("  <Demosaicing>None</Demosaicing>")
    a("  <Deinterlacing>false</Deinterlacing>")
    a("  <BackgroundColor>0;255;255;255</BackgroundColor>")
    a(f"  <AverageTimeStampsPerFrame>{tpf}</AverageTimeStampsPerFrame>")
    a(f"  <CaptureFramerate>{net_double_g(float(fps))}</CaptureFramerate>")
    a(f"  <UserFramerate>{net_double_g(1000 / (1000.0 / fps))}</UserFramerate>")
    a("  <FirstTimeStamp>0</FirstTimeStamp>")
    a("  <SelectionStart>0</SelectionStart>")
    a(f"  <SelectionEnd>{last_ts + 10 * tpf}</SelectionEnd>")
    a("  <TimeOrigin>0</TimeOrigin>")
    line_id = gid("2024/line")
    a("  <Calibration>")
    a("    <CalibrationLine>")
    a(f"      <Length>{net_single_g(length_cm)}</Length>")
    a("      <Segment>")
    a(f"        <A>{net_single_g(A[0])};{net_single_g(A[1])}</A>")
    a(f"        <B>{net_single_g(B[0])};{net_single_g(B[1])}</B>")
    a("      </Segment>")
    a(f"      <Origin>0;{net_single_g(length_cm)}</Origin>")
    a("      <Offset>0;0</Offset>")
    a("      <Axis>LineHorizontal</Axis>")
    a("    </CalibrationLine>")
    a(f"    <CalibrationDrawingId>{line_id}</CalibrationDrawingId>")
    a('    <Unit Abbreviation="cm">Centimeters</Unit>')
    a("  </Calibration>")
    a("  <Keyframes>")
    a(f'    <Keyframe id="{gid("2024/kf0")}">')
    a("      <Timestamp>0</Timestamp>")
    a("      <Name>0.00</Name>")
    a("      <Color>70;130;180</Color>")
    a("      <Drawings>")
    a(f'        <Line id="{line_id}" name="Line 1">')
    a("          <Start>340;610</Start>")
    a("          <End>940;610</End>")
    a("          <ReferenceTimestamp>0</ReferenceTimestamp>")
    a("          <ExtraData>TravelDistance</ExtraData>")
    a("          <MeasureLabel>")
    a("            <SpacePosition>610;625</SpacePosition>")
    a("            <TimePosition>0</TimePosition>")
    a("          </MeasureLabel>")
    a("          <DrawingStyle>")
    a('            <Color Key="color">')
    a("              <Value>255;255;127;0</Value>")
    a("            </Color>")
    a('            <LineSize Key="line size">')
    a("              <Value>2</Value>")
    a("            </LineSize>")
    a('            <LineShape Key="line shape">')
    a("              <Value>Solid</Value>")
    a("            </LineShape>")
    a('            <Arrows Key="arrows">')
    a("              <Value>None</Value>")
    a("            </Arrows>")
    a("          </DrawingStyle>")
    a("          <InfosFading>")
    a("            <Enabled>true</Enabled>")
    a("            <UseDefault>true</UseDefault>")
    a("            <AlwaysVisible>false</AlwaysVisible>")
    a("            <MasterFactor>1</MasterFactor>")
    a("            <OpaqueFrames>1</OpaqueFrames>")
    a("            <Frames>20</Frames>")
    a("          </InfosFading>")
    a("        </Line>")
    a("      </Drawings>")
    a("    </Keyframe>")
    a("  </Keyframes>")
    a("  <Tracks>")
    for tr in tracks:
        f0 = tr["frames"][0]
        a(f'    <Track id="{gid("2024/" + tr["name"])}" name="{tr["name"]}">')
        a(f"      <TimePosition>{f0 * tpf}</TimePosition>")
        a(f"      <Visible>{f0 * tpf}</Visible>")
        a("      <Invisible>-1</Invisible>")
        a("      <ExtraData>Name</ExtraData>")
        a("      <Marker>Cross</Marker>")
        a("      <TrackerParameters>")
        a("        <SimilarityThreshold>0.5</SimilarityThreshold>")
        a("        <TemplateUpdateThreshold>0.8</TemplateUpdateThreshold>")
        a("        <RefinementNeighborhood>1</RefinementNeighborhood>")
        a("        <SearchWindow>256;144</SearchWindow>")
        a("        <BlockWindow>64;36</BlockWindow>")
        a("      </TrackerParameters>")
        a(f'      <TrackPointList Count="{len(tr["frames"])}">')
        first_px = None
        for f in tr["frames"]:
            X, Y = tr["fn"](f / fps)
            px, py = to_px(X, Y)
            if first_px is None:
                first_px = (px, py)
            a(f"        <TrackPoint>{net_single_g(px)};{net_single_g(py)};{f * tpf}</TrackPoint>")
        a("      </TrackPointList>")
        a(f'      <MainLabel Text="{tr["name"]}">')
        a(f"        <SpacePosition>{round(first_px[0]) + 10};{round(first_px[1]) - 30}</SpacePosition>")
        a(f"        <TimePosition>{f0 * tpf}</TimePosition>")
        a("      </MainLabel>")
        a("      <SeeFuture>true</SeeFuture>")
        a("      <ShowTrackLabel>false</ShowTrackLabel>")
        a("      <ShowKeyframeLabels>true</ShowKeyframeLabels>")
        a("      <UseKeyframeColors>true</UseKeyframeColors>")
        a("      <IsInteractiveTrack>true</IsInteractiveTrack>")
        a("      <ShowRotationCircle>false</ShowRotationCircle>")
        a("      <DrawingStyle>")
        a('        <Color Key="color">')
        a(f"          <Value>{tr['color']}</Value>")
        a("        </Color>")
        a('        <LineSize Key="line size">')
        a("          <Value>3</Value>")
        a("        </LineSize>")
        a('        <TrackShape Key="track shape">')
        a("          <Value>Solid;false</Value>")
        a("        </TrackShape>")
        a('        <FontSize Key="label size">')
        a("          <Value>8</Value>")
        a("        </FontSize>")
        a("      </DrawingStyle>")
        a("    </Track>")
    a("  </Tracks>")
    a(f'  <CoordinateSystem id="{gid("2024/cs")}" name="Coordinate system 1">')
    a("    <Position>340;610</Position>")
    a("    <ReferenceTimestamp>0</ReferenceTimestamp>")
    a("    <Visible>false</Visible>")
    a("    <ShowGrid>true</ShowGrid>")
    a("    <ShowGraduations>true</ShowGraduations>")
    a("    <DrawingStyle>")
    a('      <Color Key="line color">')
    a("        <Value>255;255;0;0</Value>")
    a("      </Color>")
    a("    </DrawingStyle>")
    a("  </CoordinateSystem>")
    a(f'  <TestGrid id="{gid("2024/tg")}" name="Camera test grid 1">')
    a("    <Visible>false</Visible>")
    a("    <ShowHorizontalAxis>true</ShowHorizontalAxis>")
    a("    <ShowVerticalAxis>true</ShowVerticalAxis>")
    a("    <ShowFraming>true</ShowFraming>")
    a("    <ShowThirds>false</ShowThirds>")
    a("    <DrawingStyle>")
    a('      <Color Key="color">')
    a("        <Value>255;255;0;0</Value>")
    a("      </Color>")
    a("    </DrawingStyle>")
    a("  </TestGrid>")
    a("  <Trackability />")
    a("  <VideoFilters />")
    a("</KinoveaVideoAnalysis>")
    write(fname, "\n".join(L), "\r\n", bom=True)
    kva_expected(fname, tracks, fps, tpf, 0, "cm", 0.01,
                 "Kinovea 2024.1 .kva (KVA FormatVersion 2.0)",
                 {"type": "line", "segment_px": [list(A), list(B)], "length": length_cm,
                  "unit": "cm", "origin_px": list(A), "axis": "LineHorizontal",
                  "world_from_image": "X = (px - 340) * (200/600) cm ; Y = (610 - py) * (200/600) cm (Y up)"})


def kva_095(fname):
    """Kinovea 0.9.5 MetadataSerializer.WriteXml, saved on a French Windows
    (CurrentCulture fr-FR: UserX/UserY use a decimal comma)."""
    fps, tpf = 25, 512
    img_w, img_h = 1920, 1080
    A = (260.0, 940.0)
    B = (1460.0, 940.0)             # 1200 px = 1.5 m
    length_m = 1.5
    s = length_m / (B[0] - A[0])    # m per px

    def to_px(X, Y):
        return A[0] + X / s, A[1] - Y / s

    tracks = [
        dict(name="Hanche", frames=list(range(0, 22)), color="255;100;149;237",
             fn=lambda t: (0.35 + 1.1 * t, 0.92 + 0.03 * math.cos(2 * math.pi * 1.8 * t)),
             sample_frames=[0, 21]),
        dict(name="Genou", frames=list(range(2, 18)), color="255;178;34;34",
             fn=lambda t: (0.30 + 1.2 * t, 0.50 + 0.02 * math.sin(2 * math.pi * 1.8 * t)),
             sample_frames=[2, 10]),
    ]

    def usertime(ts):
        # FrameServerPlayer.TimeStampsToTimecode(ts, Absolute, Unknown->ClassicTime, false)
        frames = round(ts / (tpf * fps / fps))
        ms = frames * (1000.0 / fps)
        seconds = int(ms / 1000)
        msr = ms % 1000
        cs = round(int(msr) / 10.0)
        if cs == 100:
            cs, seconds = 0, seconds + 1
        return f"{seconds}.{cs:02d}"

    L = []
    a = L.append
    a('<?xml version="1.0" encoding="utf-8"?>')
    a("<KinoveaVideoAnalysis>")
    a("  <FormatVersion>2.0</FormatVersion>")
    a("  <Producer>Kinovea.0.9.5</Producer>")
    a("  <OriginalFilename>course_profil</OriginalFilename>")
    a("  <FullPath>D:\\Analyse\\course_profil.mp4</FullPath>")
    a(f"  <ImageSize>{img_w};{img_h}</ImageSize>")
    a("  <Mirror>false</Mirror>")
    a(f"  <AverageTimeStampsPerFrame>{tpf}</AverageTimeStampsPerFrame>")
    a(f"  <CaptureFramerate>{net_double_g(float(fps))}</CaptureFramerate>")
    a(f"  <UserFramerate>{net_double_g(1000 / (1000.0 / fps))}</UserFramerate>")
    a("  <FirstTimeStamp>0</FirstTimeStamp>")
    a("  <SelectionStart>0</SelectionStart>")
    a("  <TimeOrigin>0</TimeOrigin>")
    line_id = gid("095/line")
    a("  <Calibration>")
    a("    <CalibrationLine>")
    a(f"      <Length>{net_single_g(length_m)}</Length>")
    a("      <Segment>")
    a(f"        <A>{net_single_g(A[0])};{net_single_g(A[1])}</A>")
    a(f"        <B>{net_single_g(B[0])};{net_single_g(B[1])}</B>")
    a("      </Segment>")
    a(f"      <Origin>0;{net_single_g(length_m)}</Origin>")
    a("      <Axis>LineHorizontal</Axis>")
    a("    </CalibrationLine>")
    a(f"    <CalibrationDrawingId>{line_id}</CalibrationDrawingId>")
    a('    <Unit Abbreviation="m">Meters</Unit>')
    a("  </Calibration>")
    a("  <Keyframes>")
    a(f'    <Keyframe id="{gid("095/kf0")}">')
    a('      <Position UserTime="0.00">0</Position>')
    a("      <Drawings>")
    a(f'        <Line id="{line_id}" name="Ligne 1">')
    a("          <Start>260;940</Start>")
    a("          <End>1460;940</End>")
    a("          <ExtraData>TotalDistance</ExtraData>")
    a("          <MeasureLabel>")
    a("            <SpacePosition>830;955</SpacePosition>")
    a("            <TimePosition>0</TimePosition>")
    a("          </MeasureLabel>")
    a("          <DrawingStyle>")
    a('            <Color Key="color">')
    a("              <Value>255;255;127;0</Value>")
    a("            </Color>")
    a('            <LineSize Key="line size">')
    a("              <Value>2</Value>")
    a("            </LineSize>")
    a('            <LineShape Key="line shape">')
    a("              <Value>Solid</Value>")
    a("            </LineShape>")
    a('            <Arrows Key="arrows">')
    a("              <Value>None</Value>")
    a("            </Arrows>")
    a("          </DrawingStyle>")
    a("          <InfosFading>")
    a("            <Enabled>true</Enabled>")
    a("            <UseDefault>true</UseDefault>")
    a("            <AlwaysVisible>false</AlwaysVisible>")
    a("            <MasterFactor>1</MasterFactor>")
    a("            <OpaqueFrames>1</OpaqueFrames>")
    a("            <Frames>20</Frames>")
    a("          </InfosFading>")
    a(f'          <Measure UserLength="{net_single_fixed2(length_m, ",")}" '
      f'UserLengthInvariant="{net_single_fixed2(length_m)}" UserUnitLength="m" />')
    a("        </Line>")
    a("      </Drawings>")
    a("    </Keyframe>")
    a("  </Keyframes>")
    a("  <Tracks>")
    for tr in tracks:
        f0 = tr["frames"][0]
        a(f'    <Track id="{gid("095/" + tr["name"])}" name="{tr["name"]}">')
        a(f"      <TimePosition>{f0 * tpf}</TimePosition>")
        a("      <Mode>Complete</Mode>")
        a("      <ExtraData>None</ExtraData>")
        a("      <Marker>Cross</Marker>")
        a("      <DisplayBestFitCircle>false</DisplayBestFitCircle>")
        a("      <TrackerParameters>")
        a("        <SimilarityThreshold>0.5</SimilarityThreshold>")
        a("        <TemplateUpdateThreshold>0.8</TemplateUpdateThreshold>")
        a("        <RefinementNeighborhood>1</RefinementNeighborhood>")
        a("        <SearchWindow>384;216</SearchWindow>")
        a("        <BlockWindow>96;54</BlockWindow>")
        a("      </TrackerParameters>")
        a(f'      <TrackPointList Count="{len(tr["frames"])}" UserUnitLength="m">')
        first_px = None
        for f in tr["frames"]:
            X, Y = tr["fn"](f / fps)
            px, py = to_px(X, Y)
            if first_px is None:
                first_px = (px, py)
            # User values: GetPointAtTime on the float point -> float world coords.
            ux, uy = f32((f32(px) - A[0]) * s), f32((A[1] - f32(py)) * s)
            a(f'        <TrackPoint UserX="{net_single_fixed2(ux, ",")}" '
              f'UserXInvariant="{net_single_fixed2(ux)}" '
              f'UserY="{net_single_fixed2(uy, ",")}" '
              f'UserYInvariant="{net_single_fixed2(uy)}" '
              f'UserTime="{usertime(f * tpf)}">'
              f"{net_single_g(px)};{net_single_g(py)};{f * tpf}</TrackPoint>")
        a("      </TrackPointList>")
        a(f'      <MainLabel Text="{tr["name"]}">')
        a(f"        <SpacePosition>{round(first_px[0]) + 10};{round(first_px[1]) - 30}</SpacePosition>")
        a(f"        <TimePosition>{f0 * tpf}</TimePosition>")
        a("      </MainLabel>")
        a("      <DrawingStyle>")
        a('        <Color Key="color">')
        a(f"          <Value>{tr['color']}</Value>")
        a("        </Color>")
        a('        <LineSize Key="line size">')
        a("          <Value>3</Value>")
        a("        </LineSize>")
        a('        <TrackShape Key="track shape">')
        a("          <Value>Solid;false</Value>")
        a("        </TrackShape>")
        a("      </DrawingStyle>")
        a("    </Track>")
    a("  </Tracks>")
    a(f'  <CoordinateSystem id="{gid("095/cs")}" name="">')
    a("    <Visible>false</Visible>")
    a("    <DrawingStyle>")
    a('      <Color Key="line color">')
    a("        <Value>255;255;0;0</Value>")
    a("      </Color>")
    a("    </DrawingStyle>")
    a("  </CoordinateSystem>")
    a("  <Trackability />")
    a("</KinoveaVideoAnalysis>")
    write(fname, "\n".join(L), "\r\n", bom=True)
    kva_expected(fname, tracks, fps, tpf, 0, "m", 1.0,
                 "Kinovea 0.9.5 .kva (KVA FormatVersion 2.0, fr-FR culture)",
                 {"type": "line", "segment_px": [list(A), list(B)], "length": length_m,
                  "unit": "m", "origin_px": list(A), "axis": "LineHorizontal",
                  "world_from_image": "X = (px - 260) * (1.5/1200) m ; Y = (940 - py) * (1.5/1200) m (Y up)"})


def kva_expected(fname, tracks, fps, tpf, time_origin, unit, to_m, producer, calib):
    frames = sorted({f for tr in tracks for f in tr["frames"]})
    samples, missing = [], []
    for tr in tracks:
        for f in tr["sample_frames"]:
            X, Y = tr["fn"](f / fps)
            smp = sample(tr["name"], frames.index(f), f / fps, X, Y, to_m)
            del smp["row"]
            smp["frame"] = f
            smp["timestamp"] = f * tpf
            samples.append(smp)
        missing.append({"marker": tr["name"],
                        "frames_without_point": [f for f in frames if f not in tr["frames"]]})
    EXPECTED[fname] = {
        "format": "kinovea-kva",
        "producer": producer,
        "markers": [tr["name"] for tr in tracks],
        "points_per_marker": {tr["name"]: len(tr["frames"]) for tr in tracks},
        "n_frames": len(frames),
        "frame_span": [frames[0], frames[-1]],
        "first_time_s": r9((frames[0] * tpf - time_origin) / (tpf * fps)),
        "last_time_s": r9((frames[-1] * tpf - time_origin) / (tpf * fps)),
        "sample_rate_hz": fps,
        "time_rule": "time_s = (TrackPoint t - TimeOrigin) / (AverageTimeStampsPerFrame * UserFramerate); here AverageTimeStampsPerFrame=%d, UserFramerate=%d" % (tpf, fps),
        "length_unit": unit,
        "length_unit_in_file": True,
        "calibration": calib,
        "samples": samples,
        "missing": missing,
        "tolerance_m": 2e-6 if unit == "cm" else 2e-6,
    }


# ============================================================ Tracker
def tracker_multi(fname):
    """Tracker >= 6.0.8 File > Export > Data (ExportDataDialog.getDataString),
    3 point masses, columns x and y, Number Format = Full Precision
    (unformatted: "0.000000E0"), delimiter Tab, saved on Windows (CRLF)."""
    fps = 30
    tracks = [
        dict(name="hip", frames=list(range(0, 25)),
             fn=lambda t: (-0.40 + 1.2 * t, 0.92 + 0.03 * math.sin(2 * math.pi * 1.8 * t)),
             sample_frames=[0, 13]),
        dict(name="knee", frames=list(range(0, 25)),
             fn=lambda t: (-0.38 + 1.15 * t, 0.50 + 0.02 * math.cos(2 * math.pi * 1.8 * t)),
             sample_frames=[24]),
        dict(name="ankle", frames=list(range(2, 23)),
             fn=lambda t: (-0.35 + 1.3 * t, 0.08 + 0.5 * t - 0.6 * t * t),
             sample_frames=[2, 22]),
    ]
    D = "\t"
    out = ["#multi:"]
    row = D
    for tr in tracks:
        row += tr["name"] + D * 2
    out.append(row)
    row = "t" + D
    for tr in tracks:
        row += "x" + D + "y" + D
    out.append(row)
    fmin = min(tr["frames"][0] for tr in tracks)
    fmax = max(tr["frames"][-1] for tr in tracks)
    for i in range(fmin, fmax + 1):
        frame_time_ms = i * (1000.0 / fps)          # VideoPlayer.getFrameTime(i)
        t = frame_time_ms / 1000
        row = java_sci(t, 6)
        for tr in tracks:
            if i in tr["frames"]:
                x, y = tr["fn"](i / fps)
                row += D + java_sci(x, 6) + D + java_sci(y, 6)
            else:
                row += D + D
        out.append(row)
    write(fname, "\n".join(out) + "\n", "\r\n")
    frames = list(range(fmin, fmax + 1))
    samples, missing = [], []
    for tr in tracks:
        for f in tr["sample_frames"]:
            x, y = tr["fn"](f / fps)
            samples.append(sample(tr["name"], frames.index(f), f / fps, x, y, 1.0))
        missing.append({"marker": tr["name"],
                        "rows": [frames.index(f) for f in frames if f not in tr["frames"]]})
    EXPECTED[fname] = {
        "format": "tracker-export-data-multi",
        "producer": "Tracker 6.0.8 or later, File > Export > Data..., 3 tracks, Full Precision, Tab",
        "delimiter": "\t",
        "decimal_separator": ".",
        "line_ending": "CRLF",
        "header_lines": 3,
        "markers": [tr["name"] for tr in tracks],
        "columns_per_marker": ["x", "y"],
        "n_frames": len(frames),
        "first_time_s": r9(frames[0] / fps),
        "last_time_s": r9(frames[-1] / fps),
        "sample_rate_hz": fps,
        "length_unit": "m",
        "length_unit_in_file": False,
        "length_unit_note": "Tracker writes no unit; values are in whatever unit the calibration stick/tape was given (here metres).",
        "samples": samples,
        "missing": missing,
        "tolerance_m": 1e-6,
    }


def tracker_single(fname):
    """Tracker <= 6.0.7 table copy / Export Data (single track), OSP DataTable
    getData unformatted pattern "0.000000000E0", LF line endings, like
    /work/shared/data/text/balltoss_tracker.txt."""
    fps = 30
    Lp, th0, period = 0.65, 0.4, 1.4

    def fn(t):
        th = th0 * math.cos(2 * math.pi * t / period)
        return Lp * math.sin(th), -Lp * math.cos(th)

    frames = list(range(0, 21))
    out = ["mass_B", "t\tx\ty"]
    for i in frames:
        t = i * (1000.0 / fps) / 1000
        x, y = fn(i / fps)
        out.append("\t".join([java_sci(t, 9), java_sci(x, 9), java_sci(y, 9)]))
    write(fname, "\n".join(out) + "\n", "\n")
    samples = []
    for f in [0, 10, 20]:
        x, y = fn(f / fps)
        samples.append(sample("mass_B", f, f / fps, x, y, 1.0))
    EXPECTED[fname] = {
        "format": "tracker-table-single",
        "producer": "Tracker <= 6.0.7 (OSP DataTable.getData, unformatted), like balltoss_tracker.txt",
        "delimiter": "\t",
        "decimal_separator": ".",
        "line_ending": "LF",
        "header_lines": 2,
        "markers": ["mass_B"],
        "marker_name_note": "Tracker replaces spaces by '_' in this header line: the track was called \"mass B\" in Tracker.",
        "columns_per_marker": ["x", "y"],
        "n_frames": len(frames),
        "first_time_s": 0.0,
        "last_time_s": r9(frames[-1] / fps),
        "sample_rate_hz": fps,
        "length_unit": "m",
        "length_unit_in_file": False,
        "samples": samples,
        "missing": [{"marker": "mass_B", "rows": []}],
        "tolerance_m": 1e-9,
        "analytic": "pendulum, L=0.65 m, theta(t)=0.4*cos(2*pi*t/1.4); x=L*sin(theta), y=-L*cos(theta)",
    }


# ============================================================ main
def main():
    # 1a  Kinovea CSV, French locale (list ';', decimal ','), 25 fps, 3 tracks.
    kinovea_traj_csv(
        "kinovea_trajectories_fr.csv",
        [
            dict(name="Hanche", frames=list(range(0, 20)),
                 fn=lambda t: (20.0 + 150.0 * t, 92.0 + 3.0 * math.sin(2 * math.pi * 1.6 * t)),
                 sample_frames=[0, 7]),
            dict(name="Genou", frames=list(range(3, 18)),
                 fn=lambda t: (28.0 + 140.0 * t, 50.0 + 2.0 * math.cos(2 * math.pi * t)),
                 sample_frames=[3, 17]),
            dict(name="Cheville", frames=list(range(1, 20)),
                 fn=lambda t: (35.0 + 120.0 * t, 8.0 + 12.0 * t - 10.0 * t * t),
                 sample_frames=[19]),
        ],
        fps=25, origin_frame=0, listsep=";", dec=",",
        note="fr-FR Windows: list separator ';' and decimal ','. Column order follows the first timestamp of each track (Hanche f0, Cheville f1, Genou f3), not creation order.")
    # 1a  Kinovea CSV, English locale (list ',', decimal '.'), 30 fps,
    #     time origin moved to frame 6 -> negative times at the start.
    kinovea_traj_csv(
        "kinovea_trajectories_en.csv",
        [
            dict(name="Trajectory 1", frames=list(range(0, 22)),
                 fn=lambda t: (60.0 + 240.0 * t, 120.0 + 300.0 * t - 490.0 * t * t),
                 sample_frames=[0, 6, 21]),
            dict(name="Trajectory 2", frames=list(range(2, 24)),
                 fn=lambda t: (55.0 + 180.0 * t, 40.0 + 25.0 * math.sin(2 * math.pi * 1.25 * t)),
                 sample_frames=[2, 23]),
        ],
        fps=30, origin_frame=6, listsep=",", dec=".",
        note="en-US: list separator ',' and decimal '.'. The user set the time origin at the 7th frame, so the first rows have negative times.")
    # 1b  Kinovea angular kinematics export (German UI), degrees.
    kinovea_dialog_csv(
        "kinovea_angular_kinematics_de.csv", "Zeit (ms)",
        [
            dict(name="Kniewinkel", frames=list(range(0, 21)),
                 fn=lambda t: 170.0 - 60.0 * (1 - math.cos(2 * math.pi * t / 0.7)) / 2,
                 sample_frames=[0, 10]),
            dict(name="H\u00fcftwinkel", frames=list(range(3, 21)),
                 fn=lambda t: 175.0 - 35.0 * (1 - math.cos(2 * math.pi * t / 0.7)) / 2,
                 sample_frames=[3, 20]),
        ],
        fps=30, listsep=";", dec=",", kind="angle", unit_to_si=None, unit_name="deg",
        note="de-DE UI and locale. Angle values in degrees (default angle unit); header cells are the angle drawing names.")
    # extra  Kinovea linear kinematics export, Horizontal position (cm).
    kinovea_dialog_csv(
        "kinovea_linear_kinematics_horizontal_en.csv", "Time (ms)",
        [
            dict(name="Hip", frames=list(range(0, 15)),
                 fn=lambda t: 20.0 + 150.0 * t, sample_frames=[0, 14]),
            dict(name="Knee", frames=list(range(2, 15)),
                 fn=lambda t: 25.0 + 140.0 * t, sample_frames=[2]),
        ],
        fps=30, listsep=",", dec=".", kind="linear", unit_to_si=0.01, unit_name="cm",
        note="Only ONE quantity per file (here horizontal position X in cm); the Y coordinate needs a second export with 'Vertical position'.")
    # 1c  Kinovea KVA files.
    kva_2024("kinovea_2024_two_tracks_line_calibration.kva")
    kva_095("kinovea_095_two_tracks_line_calibration_fr.kva")
    # 2a / 2b  Tracker.
    tracker_multi("tracker_multi_hip_knee_ankle.txt")
    tracker_single("tracker_single_mass_B.txt")

    with open(os.path.join(HERE, "expected.json"), "w", encoding="utf-8") as fh:
        json.dump(EXPECTED, fh, indent=2, ensure_ascii=False)
        fh.write("\n")


if __name__ == "__main__":
    main()
