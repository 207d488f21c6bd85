#!/usr/bin/env bash
# Runs the fuzz targets for RUNS executions each (default 1,000,000) with libFuzzer through
# cargo fuzz (nightly toolchain; `cargo install cargo-fuzz`). An input slower than 1 s or a
# process above 2 GB RSS counts as a failure, like a crash. New corpus entries go to
# corpus-run/ (ignored by git); crashes to artifacts/TARGET/. Copy a fixed crash into
# regressions/TARGET/ so that `cargo test` replays it.
#
#   bash fuzz/run.sh                 # all targets
#   TARGETS="ply obj" RUNS=100000 bash fuzz/run.sh
set -euo pipefail
cd "$(dirname "$0")"
runs=${RUNS:-1000000}
mkdir -p logs
for t in ${TARGETS:-pose_json obj gltf ply safetensors dataset keypoint_json numpy pickle keypoints2d camera depth}; do
  mkdir -p "corpus-run/$t"
  echo "== $t ($runs runs)"
  cargo +nightly fuzz run -O "$t" "corpus-run/$t" "corpus/$t" -- \
    -runs="$runs" -timeout=1 -rss_limit_mb=2048 -malloc_limit_mb=2048 -print_final_stats=1 \
    >"logs/$t.log" 2>&1 || { echo "$t: FAILED (see fuzz/logs/$t.log)"; tail -30 "logs/$t.log"; exit 1; }
  grep -E "^stat::number_of_executed_units|^Done" "logs/$t.log" || true
done
