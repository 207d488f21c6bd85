#!/usr/bin/env bash
# Runs the fuzz targets for RUNS executions each (default 1,000,000) with libFuzzer and
# AddressSanitizer (nightly toolchain). Through cargo fuzz where it is installed
# (`cargo install cargo-fuzz`); otherwise the targets are built here with the flags cargo fuzz
# passes (`cargo +nightly build` with sanitizer coverage, `--cfg fuzzing`,
# `-Zsanitizer=address`), dead code stripped as by `cargo fuzz --strip-dead-code` (kept, it
# makes pulp's unused SIMD casts fail to compile on nightly 1.97), and the libFuzzer binaries
# run directly. An input slower than 1 s or a process above 2 GB RSS counts as a failure,
# like a crash. New corpus entries go to corpus-run/ (ignored by git); crashes to
# artifacts/TARGET/. Copy a fixed crash into regressions/TARGET/ so that `cargo test`
# replays it.
#
#   bash fuzz/run.sh                 # all targets
#   TARGETS="ply obj" RUNS=100000 bash fuzz/run.sh
set -euo pipefail
cd "$(dirname "$0")"
runs=${RUNS:-1000000}
targets=${TARGETS:-pose_json obj gltf ply safetensors dataset keypoint_json numpy pickle keypoints2d camera depth image rig}
host=$(rustc -vV | sed -n 's/^host: //p')
libfuzzer_args=(-runs="$runs" -timeout=1 -rss_limit_mb=2048 -malloc_limit_mb=2048 -print_final_stats=1)
mkdir -p logs
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  echo "cargo fuzz is not installed: building the targets with its flags"
  export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Zsanitizer=address"
  bins=()
  for t in $targets; do bins+=(--bin "$t"); done
  cargo +nightly build --release --target "$host" "${bins[@]}" >logs/build.log 2>&1 \
    || { echo "build FAILED (see fuzz/logs/build.log)"; tail -30 logs/build.log; exit 1; }
  direct=1
fi
for t in $targets; do
  mkdir -p "corpus-run/$t" "artifacts/$t"
  echo "== $t ($runs runs)"
  if [ -n "${direct:-}" ]; then
    run=("target/$host/release/$t" -artifact_prefix="artifacts/$t/" "corpus-run/$t" "corpus/$t")
  else
    run=(cargo +nightly fuzz run -O "$t" "corpus-run/$t" "corpus/$t" --)
  fi
  "${run[@]}" "${libfuzzer_args[@]}" >"logs/$t.log" 2>&1 \
    || { echo "$t: FAILED (see fuzz/logs/$t.log)"; tail -30 "logs/$t.log"; exit 1; }
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|^Done" "logs/$t.log" || true
done
