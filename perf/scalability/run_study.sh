#!/usr/bin/env bash
# Scalability study (paper section 5.3, Figure 6) on this machine: runs the four series of
# `spmmrt bench --suite scalability` REPEAT times (512 x 512 unless RES=WxH is set), writes
# docs/scalability/scalability-runK.{csv,json,log} and the PNG plots + fits (medians across
# the runs). Usage (from the repository root):
#   perf/scalability/run_study.sh [BUILD_DIR]        # default BUILD_DIR=build
# Environment: REPEAT=N runs (default 3, ~1 min each here), RES=256x256 for a quicker,
# lower-resolution run, FRAMES=N timed frames per point (default 11, 9 for the triangle
# series; 2 warm-up frames each). FIRST=K numbers the runs from K (to add runs to a study).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-build}"
out="$root/docs/scalability"
mkdir -p "$out"
repeat="${REPEAT:-3}"
first="${FIRST:-1}"
for ((k = first; k < first + repeat; ++k)); do
  args=(bench --suite scalability --csv "$out/scalability-run$k.csv" --json "$out/scalability-run$k.json")
  [[ -n "${RES:-}" ]] && args+=(--res "$RES")
  [[ -n "${FRAMES:-}" ]] && args+=(--frames "$FRAMES")
  start=$(date +%s)
  "$root/$build/spmmrt" "${args[@]}" 2> >(tee "$out/scalability-run$k.log" >&2)
  echo "run $k wall time: $(( $(date +%s) - start )) s" | tee -a "$out/scalability-run$k.log"
done
/usr/bin/python3 "$root/perf/scalability/plot.py" "$out" "$out"/scalability-run*.csv
