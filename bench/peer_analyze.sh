#!/usr/bin/env bash
# The whole `kinanim analyze DIR --filter 6 --out OUT` against its numpy/scipy peer
# (bench/peer_analyze.py, the same files written the same durable way), each timed as a whole
# process (interpreter start and imports included), alternating runs, best of N each; then the
# peer's outputs checked against kinanim's (bench/peer_analyze.py --compare).
#   bench/peer_analyze.sh TRIALS_DIR [N] [WORKDIR]
# N defaults to 3, WORKDIR to target/bench-peer. Environment: KINANIM (default
# target/release/kinanim, built beforehand with `cargo build --release`), PYTHON (default
# python3; needs numpy and scipy), PEER_ARGS (extra options for the peer, e.g. `--jobs 2` or
# `--sync fs`).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
trials=${1:?usage: bench/peer_analyze.sh TRIALS_DIR [N] [WORKDIR]}
runs=${2:-3}
work=${3:-$root/target/bench-peer}
kinanim=${KINANIM:-$root/target/release/kinanim}
python=${PYTHON:-python3}
peer_args=${PEER_ARGS:-}
[ -x "$kinanim" ] || { echo "no $kinanim: build it first (cargo build --release)" >&2; exit 1; }
"$python" -c 'import numpy, scipy' || { echo "$python lacks numpy or scipy" >&2; exit 1; }
mkdir -p "$work"
out_k="$work/out_kinanim"; out_p="$work/out_peer"
count=$(find "$trials" -maxdepth 1 -name '*.csv' | wc -l)

# Seconds for one whole process, outputs to a fresh folder, its console output dropped.
timed() {
  local out=$1; shift
  rm -rf "$out"
  local start end
  start=$(date +%s.%N)
  "$@" > /dev/null
  end=$(date +%s.%N)
  awk "BEGIN { printf \"%.3f\", $end - $start }"
}

best_k=1e9; best_p=1e9; pairs=""
for run in $(seq "$runs"); do
  k=$(timed "$out_k" "$kinanim" analyze "$trials" --filter 6 --out "$out_k")
  # shellcheck disable=SC2086
  p=$(timed "$out_p" "$python" "$root/bench/peer_analyze.py" "$trials" --filter 6 --out "$out_p" $peer_args)
  pairs="$pairs $(awk "BEGIN { printf \"%.1f\", $p / $k }")"
  best_k=$(awk "BEGIN { print ($k < $best_k) ? $k : $best_k }")
  best_p=$(awk "BEGIN { print ($p < $best_p) ? $p : $best_p }")
  echo "run $run: kinanim $k s, peer $p s"
done
ratio=$(awk "BEGIN { printf \"%.1f\", $best_p / $best_k }")
echo "$count trials in $trials; best of $runs, alternating: kinanim $best_k s, numpy/scipy peer $best_p s${peer_args:+ ($peer_args)}: kinanim ${ratio}× faster (run by run:$pairs)"
echo "--- the peer's outputs against kinanim's:"
"$python" "$root/bench/peer_analyze.py" --compare "$out_p" "$out_k"
