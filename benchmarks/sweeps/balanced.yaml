# docs/results.md, "The seed's three claims", claim (b): each balanced preset (§5.5.1,
# the trunk locked) against the same symmetry without the locks, three seeds at 3M
# decisions, each run evaluated over 16 held speeds x 10 s. The three pairs of
# docs/results.md: velocity-run-antisymmetric / biped-balanced, velocity-run-symmetric /
# kangaroo-balanced, velocity-run-gallop / gallop-balanced (compare-*.json).
#   anima sweep benchmarks/sweeps/balanced.yaml
specs:
  - ../../presets/velocity-run-antisymmetric.yaml
  - ../../presets/biped-balanced.yaml
  - ../variants/velocity-run-symmetric.yaml
  - ../../presets/kangaroo-balanced.yaml
  - ../variants/velocity-run-gallop.yaml
  - ../../presets/gallop-balanced.yaml
seeds: 3
steps: 3000000
evals:
  - {sweep: CoMVelX}
