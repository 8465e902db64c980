#!/usr/bin/env bash
# kinanim track against trackpy (PyPI) on two rendered 1280x720 throws with known truth, in one
# run: accuracy against the truth and time per frame. Needs python3 with trackpy and numpy
# (PYTHON=/path/to/python to choose one).
#   bench/trackpy_compare.sh [WORKDIR]
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-target/bench-trackpy}
mkdir -p "$work"
cargo build --release -q -p kinanim-testkit --example throw_video
cargo build --release -q
videos=()
for seed in 1 7; do
  f="$work/throw_$seed.mp4"
  [ -s "$f" ] && [ -s "$work/throw_$seed.truth.csv" ] || target/release/examples/throw_video "$f" 1280x720 "$seed" > /dev/null
  videos+=("$f")
done
"${PYTHON:-python3}" bench/trackpy_compare.py target/release/kinanim "${videos[@]}"
