# docs/results.md, "The seed's three claims, head to head", claim (a): velocity-run
# (no symmetry) against velocity-run-antisymmetric (every pair A), 6M decisions, five
# seeds, each run evaluated over 16 held speeds x 10 s. The 3M table is the same file
# with steps: 3000000 (and seeds: 3).
#   anima sweep benchmarks/sweeps/antisymmetry.yaml
# The runs of `benchmarks/results.py compare velocity-run velocity-run-antisymmetric
# --steps 6000000 --runs runs/results/at6M` count as finished trials:
#   anima sweep benchmarks/sweeps/antisymmetry.yaml --runs runs/results/at6M/compare
specs: [../../presets/velocity-run.yaml, ../../presets/velocity-run-antisymmetric.yaml]
seeds: 5
steps: 6000000
evals:
  - {sweep: CoMVelX}
