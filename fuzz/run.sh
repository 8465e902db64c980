#!/usr/bin/env bash
# Runs one fuzz target with the project's limits, one process and one job.
#
#   fuzz/run.sh TARGET [SECONDS] [extra libFuzzer flags…]     (TARGET: csv_text trc c3d bvh)
#
# Stable toolchain: RUSTC_BOOTSTRAP=1 lets cargo-fuzz pass its -Z flags. AddressSanitizer
# works here; SANITIZER=none fuzz/run.sh … runs without it (faster, catches only panics,
# aborts, timeouts and OOM). With -jobs=1 -workers=1 libFuzzer runs the fuzzer in one child
# process whose output goes to ./fuzz-0.log, so this runs from fuzz/artifacts/TARGET/ (which
# is gitignored): the log is fuzz/artifacts/TARGET/fuzz-0.log, crashes beside it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
target="${1:?usage: fuzz/run.sh TARGET [SECONDS] [libFuzzer flags…]}"
seconds="${2:-600}"
shift $(( $# >= 2 ? 2 : 1 ))
case "$target" in
    c3d) max_len=1048576 ;;
    csv_text | trc | bvh) max_len=65536 ;;
    *) echo "unknown target $target (csv_text, trc, c3d, bvh)" >&2; exit 2 ;;
esac
mkdir -p "$here/corpus/$target" "$here/artifacts/$target"
cd "$here/artifacts/$target"
rm -f fuzz-0.log
status=0
RUSTC_BOOTSTRAP=1 cargo fuzz run --fuzz-dir "$here" -s "${SANITIZER:-address}" "$target" "$here/corpus/$target" -- \
    -jobs=1 -workers=1 -timeout=10 -rss_limit_mb=2048 -max_len="$max_len" \
    -dict="$here/dict/$target.dict" -max_total_time="$seconds" -print_final_stats=1 "$@" || status=$?
# The summary: the last status line (cov, ft, corp, exec/s), the final stats and any finding.
grep -E '^#[0-9]+' fuzz-0.log | tail -n 1 || true
grep -E '^(stat::|Done |==[0-9]+==ERROR|SUMMARY|artifact_prefix|Test unit written|.*panicked at)' fuzz-0.log | awk '!seen[$0]++' || true
echo "corpus: $(ls "$here/corpus/$target" | wc -l) files, $(du -sh "$here/corpus/$target" | cut -f1)"
exit "$status"
