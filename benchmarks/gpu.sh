#!/usr/bin/env bash
# The MJX benchmark (issue 6): the device, physics-only and end-to-end training
# throughput at 4096 and 16384 characters, then presets/velocity-run.yaml trained
# on MJX for a fixed budget and its `anima eval` metrics (evaluated on the CPU
# backend: the policy does not depend on the backend it was trained on).
# Meant to finish within 10 minutes on one H100 (JAX with CUDA installed).
#
#   benchmarks/gpu.sh            # on a GPU machine
#   benchmarks/gpu.sh --small    # the same sections, tiny sizes, on the CPU
#                                # (ANIMA_BENCH_SMALL=1 does the same)
#
# Outputs go to $ANIMA_BENCH_DIR (default runs/gpu-bench); compiled code is kept
# in $JAX_COMPILATION_CACHE_DIR (default $ANIMA_BENCH_DIR/jax-cache), so a second
# run skips most compilation.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-.venv/bin/python}
ANIMA=${ANIMA:-.venv/bin/anima}
SMALL=${ANIMA_BENCH_SMALL:-0}
[[ "${1:-}" == "--small" ]] && SMALL=1
OUT=${ANIMA_BENCH_DIR:-runs/gpu-bench}
mkdir -p "$OUT"
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-$OUT/jax-cache}
export JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=${JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS:-1}

if [[ "$SMALL" == 1 ]]; then
  export JAX_PLATFORMS=${JAX_PLATFORMS:-cpu}
  NSIM=(64); SECS=1; ITERS=1
  ENVS=64; UNROLL=8; BATCH=128; STEPS=1024
  EVAL=(--episodes 2 --seconds 2)
else
  NSIM=(4096 16384); SECS=5; ITERS=3
  # GPU learner settings: 4096 characters x 16 steps = 65,536 decisions per update,
  # 8 minibatches of 8192 x 4 epochs (Brax-like), the fast preset's 2x256 network
  ENVS=4096; UNROLL=16; BATCH=8192; STEPS=${ANIMA_BENCH_STEPS:-40000000}
  EVAL=(--episodes 64 --seconds 10)
fi

echo "== device"
if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true
else
  echo "nvidia-smi: not found (no NVIDIA GPU here)"
fi
"$PY" -c "import jax; d = jax.devices()[0]; print(f'device: {d.device_kind} ({d.platform}), jax {jax.__version__}')"

# the preset with the learner settings above (the spec itself unchanged)
SPEC="$OUT/velocity-run-mjx.yaml"
"$PY" - "$SPEC" "$ENVS" "$UNROLL" "$BATCH" <<'EOF'
import sys
from anima import spec as spec_lib
out, envs, unroll, batch = sys.argv[1], *map(int, sys.argv[2:])
import yaml
data = yaml.safe_load(spec_lib.dump(spec_lib.load("presets/velocity-run.yaml")))
data["physics"] = {**(data.get("physics") or {}), "backend": "mjx"}
data["training"] = {**(data.get("training") or {}), "envs": envs, "unroll": unroll,
                    "batch_size": batch}
with open(out, "w") as f:
    f.write(spec_lib.dump(spec_lib.from_dict(data)))
EOF

echo "== physics and training throughput (MJX; a decision is one character's control step;"
echo "   in brackets the CPU backend, mujoco.batch on every core, in the same run)"
"$PY" benchmarks/gpu.py --spec "$SPEC" --nsim "${NSIM[@]}" --seconds "$SECS" --iterations "$ITERS" \
  --cpu-baseline

echo "== training $SPEC on MJX: $STEPS decisions, $ENVS characters"
rm -rf "$OUT/velocity-run"
start=$(date +%s)
"$ANIMA" train "$SPEC" --backend mjx --steps "$STEPS" --run-dir "$OUT/velocity-run"
echo "training wall time: $(( $(date +%s) - start )) s"

echo "== eval (CPU backend)"
"$ANIMA" eval "$OUT/velocity-run" "${EVAL[@]}" --json
