#!/usr/bin/env bash
# Keep a sweep's trials in the repository: each trial's spec, report rows, `done`, cached
# evaluations and newest checkpoint, copied from RUNS (where the sweep trains them) into
# DEST (benchmarks/trials/, the trials behind docs/results.md). A trial still training
# keeps its newest checkpoint too, so `anima sweep SWEEP.yaml --runs DEST` on another
# machine resumes it, and finished trials count as done there (docs/sweeps.md).
#   benchmarks/keep_trials.sh runs/results/compare benchmarks/trials
set -euo pipefail
runs=${1:?RUNS}; dest=${2:?DEST}
for trial in "$runs"/*/; do
  name=$(basename "$trial")
  newest=$(ls "$trial"checkpoints/step_*.ckpt 2>/dev/null | sort | tail -1 || true)
  [ -n "$newest" ] || continue
  mkdir -p "$dest/$name/checkpoints"
  cp "$trial"spec.yaml "$trial"metrics.jsonl "$dest/$name/"
  [ -f "$trial"done ] && cp "$trial"done "$dest/$name/"
  [ -d "$trial"evals ] && cp -r "$trial"evals "$dest/$name/"
  rm -f "$dest/$name"/checkpoints/step_*.ckpt
  cp "$newest" "$dest/$name/checkpoints/"
  echo "$name: $(basename "$newest")"
done
