# docs/results.md, "locks that fade out": biped-balanced-fading (its trunk locks fade
# out from 1.5M to 3.5M decisions) against velocity-run-antisymmetric (never locked)
# and biped-balanced (locked throughout), 5M decisions, each evaluated without its
# locks over 16 held speeds (`anima eval --sweep CoMVelX --without-locks`).
#   anima sweep benchmarks/sweeps/fading.yaml [--runs runs/results/compare]
specs:
  - ../../presets/biped-balanced-fading.yaml
  - ../../presets/velocity-run-antisymmetric.yaml
  - ../../presets/biped-balanced.yaml
seeds: 3
steps: 5000000
evals:
  - {sweep: CoMVelX, without_locks: true}
