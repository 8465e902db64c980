"""kinanim track against trackpy on the same rendered throws, in one run on this machine.

Each video is decoded once by ffmpeg (rgb24, as kinanim decodes it); trackpy.locate finds
features in every frame's min(R, G, B) image (the score kinanim detects white markers by:
the orange ball and the skin stay dark in it), and `kinanim track --pixels` tracks the same
video. Both are scored against the generator's truth (OUT.truth.csv from the throw_video
example): each true marker sample matched to the nearest reported position within 2 px.

    bench/trackpy_compare.sh            (renders the videos, builds kinanim, runs this)
    python bench/trackpy_compare.py KINANIM VIDEO.mp4 ...
"""

import csv
import subprocess
import sys
import time

import numpy as np
import trackpy

trackpy.quiet()

# trackpy's settings, the most accurate of a small grid tried on seed 1 (diameter 11-17,
# minmass 500-1500, threshold 10-20): RMS 0.64 px at diameter 11 or 13 (a 13 px window cuts
# the 7 px hip marker), 0.28 px at 15, 0.27 px at 17 with 6 markers missed. Markers are 3-7 px
# in radius; the feature diameter must be odd.
DIAMETER = 15
# The least integrated brightness of a feature: keeps every marker (radius 3 px and up).
MINMASS = 1200
# Bandpassed values below this are not local maxima: without it the wall's noise gives
# thousands a frame, refined one by one (1.9 s a frame).
THRESHOLD = 20


def frames(path):
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height",
         "-of", "csv=p=0", path], capture_output=True, text=True, check=True)
    w, h = (int(x) for x in probe.stdout.strip().split(","))
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", path, "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, h, w, 3)


def truth_of(path):
    out = {}
    with open(path.removesuffix(".mp4") + ".truth.csv") as f:
        for row in csv.DictReader(f):
            out.setdefault(int(row["frame"]), []).append((row["name"], float(row["u_px"]), float(row["v_px"])))
    return out


def score(found_per_frame, truth):
    """RMS and worst error of matched samples, missed samples, reports matching nothing."""
    errs, missed, extra = [], 0, 0
    for f, markers in truth.items():
        pts = found_per_frame.get(f, np.zeros((0, 2)))
        used = set()
        for _, u, v in markers:
            if len(pts) == 0:
                missed += 1
                continue
            d = np.hypot(pts[:, 0] - u, pts[:, 1] - v)
            k = int(np.argmin(d))
            if d[k] < 2.0:
                errs.append(d[k])
                used.add(k)
            else:
                missed += 1
        extra += len(pts) - len(used)
    errs = np.array(errs)
    return np.sqrt(np.mean(errs ** 2)), errs.max(), len(errs), missed, extra


def kinanim_pixels(kinanim, video):
    out = video.removesuffix(".mp4") + ".kinanim_px.csv"
    t0 = time.perf_counter()
    subprocess.run([kinanim, "track", video, "--pixels", "--out", out], check=True, capture_output=True)
    seconds = time.perf_counter() - t0
    found = {}
    with open(out) as f:
        rows = [r for r in f if not r.startswith("#")]
    for row in csv.DictReader(rows):
        f = int(row["frame"])
        pts = [(float(row[c + "_u"]), float(row[c + "_v"])) for c in
               ("hip", "shoulder", "elbow", "wrist", "finger") if row[c + "_u"] != ""]
        found[f] = np.array(pts).reshape(-1, 2)
    return found, seconds


def main():
    kinanim, videos = sys.argv[1], sys.argv[2:]
    totals = {"trackpy.locate": [0.0, 0, [], 0, 0], "kinanim track": [0.0, 0, [], 0, 0]}
    for video in videos:
        truth = truth_of(video)
        imgs = frames(video)
        score_imgs = imgs.min(axis=3).astype(np.float64)
        t0 = time.perf_counter()
        found = {}
        for f, img in enumerate(score_imgs):
            feats = trackpy.locate(img, DIAMETER, minmass=MINMASS, threshold=THRESHOLD)
            found[f] = feats[["x", "y"]].to_numpy()
        tp_s = time.perf_counter() - t0
        k_found, k_s = kinanim_pixels(kinanim, video)
        for name, fnd, s in (("trackpy.locate", found, tp_s), ("kinanim track", k_found, k_s)):
            rms, worst, n, missed, extra = score(fnd, truth)
            t = totals[name]
            t[0] += s
            t[1] += len(imgs)
            t[2].append((rms, worst, n))
            t[3] += missed
            t[4] += extra
    for name, (s, n_frames, per, missed, extra) in totals.items():
        n = sum(p[2] for p in per)
        rms = np.sqrt(sum(p[0] ** 2 * p[2] for p in per) / n)
        worst = max(p[1] for p in per)
        print(f"{name:>15}: RMS {rms:.4f} px, worst {worst:.4f} px over {n} matched samples, "
              f"{missed} missed, {extra} other reports; {1e3 * s / n_frames:.2f} ms a frame")
    print("(trackpy: locating only, frames already decoded in memory; kinanim: the whole command, "
          "decoding included; trackpy reports every bright feature, kinanim the model's five markers)")


if __name__ == "__main__":
    main()
