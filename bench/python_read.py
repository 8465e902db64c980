"""Reading a C3D from Python: kinanim.read against ezc3d, in the same run.

    python bench/python_read.py [FILE.c3d] [--repeat 50]

Both read the whole file (kinanim: every point, analog channels kept; ezc3d: its default, every
point and analog channel) and the times are medians of `--repeat` runs after one warm-up.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import ezc3d
import kinanim


def median_s(f, repeat):
    f()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    here = Path(__file__).resolve()
    default = next((p / "shared/data/c3d/BMClab_Gait.c3d" for p in here.parents if (p / "shared/data").is_dir()), None)
    ap = argparse.ArgumentParser()
    ap.add_argument("file", nargs="?", default=default)
    ap.add_argument("--repeat", type=int, default=50)
    a = ap.parse_args()
    if a.file is None:
        sys.exit("no C3D file given and no shared/data beside the checkout")
    path = str(a.file)
    k = median_s(lambda: kinanim.read(path), a.repeat)
    e = median_s(lambda: ezc3d.c3d(path), a.repeat)
    t = kinanim.read(path)
    print(f"{Path(path).name}: {len(t.markers)} markers × {t.n_frames} frames")
    print(f"kinanim.read  {k * 1e3:8.2f} ms")
    print(f"ezc3d.c3d     {e * 1e3:8.2f} ms")
    print(f"ratio         {e / k:8.1f}× (ezc3d / kinanim)")


if __name__ == "__main__":
    main()
