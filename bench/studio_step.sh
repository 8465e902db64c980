#!/usr/bin/env bash
# kinanim studio: stepping through a rendered 1280×720 throw (72 frames, H.264) in headless
# Chromium, key press → frame drawn (and → the next animation frame), after the studio has
# decoded the video once. Needs node with tests/js's playwright-core and Chromium.
#   bench/studio_step.sh [WORKDIR]
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-target/bench-studio}
mkdir -p "$work"
cargo build --release -q -p kinanim-testkit --example throw_video
cargo build --release -q
video="$work/throw.mp4"
[ -s "$video" ] || target/release/examples/throw_video "$video" 1280x720 3 > /dev/null
target/release/kinanim studio "$video" > "$work/studio.out" &
studio=$!
trap 'kill $studio 2>/dev/null || true' EXIT
for _ in $(seq 50); do grep -q http "$work/studio.out" 2>/dev/null && break; sleep 0.1; done
url=$(grep -o 'http://[^ ]*' "$work/studio.out")
NODE_PATH=tests/js/node_modules node bench/studio_step.mjs "$url" 72
