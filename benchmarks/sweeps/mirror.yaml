# docs/results.md, "Mirror symmetry": velocity-run against velocity-run-mirror, three
# seeds each at 6M decisions, each run evaluated over 16 held speeds x 10 s.
#   anima sweep benchmarks/sweeps/mirror.yaml
# Runs already trained by `benchmarks/results.py compare velocity-run velocity-run-mirror
# --steps 6000000 [--only-seed K]` count as finished trials (their `done` holds the steps):
#   anima sweep benchmarks/sweeps/mirror.yaml --runs runs/results/compare
specs: [../../presets/velocity-run.yaml, ../../presets/velocity-run-mirror.yaml]
seeds: 3
steps: 6000000
evals:
  - {sweep: CoMVelX}
