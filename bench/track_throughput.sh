#!/usr/bin/env bash
# Frames per second of decoding alone and of `kinanim track` (decode + detect + track +
# calibrate + write), on rendered throw videos (10 throws each, H.264, CRF 18) at 1280×720 and
# 1920×1080, in one run on this machine. Decoding alone is the same route: ffmpeg through the
# pipe into kinanim-video, frames delivered into one recycled buffer and dropped (the
# throughput example with --decode-only), both timed as whole processes. Three alternating
# runs of each, the best of each.
#   bench/track_throughput.sh [WORKDIR]
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-target/bench-track}
mkdir -p "$work"
cargo build --release -q -p kinanim-testkit --example throw_video
cargo build --release -q -p kinanim-video --example throughput
cargo build --release -q
for size in 1280x720 1920x1080; do
  w=${size%x*}; h=${size#*x}
  list="$work/list_$size.txt"; : > "$list"
  for seed in 1 2 3 4 5 6 7 8 9 10; do
    f="$work/throw_${size}_$seed.mp4"
    [ -s "$f" ] || target/release/examples/throw_video "$f" "$size" "$seed" > /dev/null
    echo "file '$(realpath "$f")'" >> "$list"
  done
  video="$work/throws_$size.mp4"
  [ -s "$video" ] || ffmpeg -hide_banner -loglevel error -y -f concat -safe 0 -i "$list" -c copy "$video"
  scale=$(awk "BEGIN { print 200 * $w / 1280 }")
  ox=$(awk "BEGIN { print 200 * $w / 1280 }"); oy=$(awk "BEGIN { print $h - 80 * $w / 1280 }")
  frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 "$video")
  # Three alternating runs of each: this machine's neighbours make single runs vary by 10 %
  # or more; the best of each is the figure, every pair's ratio is shown too.
  best_decode=0; best_track=0; pairs=""
  for run in 1 2 3; do
    # Both timed as whole processes: probing the container, starting ffmpeg, every frame.
    start=$(date +%s.%N)
    target/release/examples/throughput "$video" --decode-only > /dev/null
    end=$(date +%s.%N)
    decode=$(awk "BEGIN { printf \"%.1f\", $frames / ($end - $start) }")
    start=$(date +%s.%N)
    target/release/kinanim track "$video" --scale "$scale" --origin "$ox,$oy" --out "$work/out_$size.csv" > /dev/null
    end=$(date +%s.%N)
    track=$(awk "BEGIN { printf \"%.1f\", $frames / ($end - $start) }")
    pairs="$pairs $(awk "BEGIN { printf \"%.2f\", $track / $decode }")"
    best_decode=$(awk "BEGIN { print ($decode > $best_decode) ? $decode : $best_decode }")
    best_track=$(awk "BEGIN { print ($track > $best_track) ? $track : $best_track }")
  done
  ratio=$(awk "BEGIN { printf \"%.2f\", $best_track / $best_decode }")
  echo "$size: $frames frames; best of 3: decode alone $best_decode frames/s, kinanim track $best_track frames/s ($ratio× decode; run by run:$pairs)"
done
