# docs/benchmarks.md, "Time to skill": kl-0.02 with the untrained policy holding the
# initial pose (init_mean: pose), the screen's candidate that fell least at 2M, in seeds
# 1 and 2, to velocity-run's bar (given up at 5M), as time-to-bar.yaml measures fast.
# Each trial's learning rate decays over 10M decisions; evaluated every 500k decisions.
#   anima sweep benchmarks/sweeps/time-to-bar-init-pose.yaml --runs runs/sweeps/time-to-bar/trials
# Run 2026-12-22: seed 1 met the bar at 3.0M, seed 2 at 2.5M (kl-0.02: 2.5M in both).
spec: ../../presets/velocity-run.yaml
seeds: [1, 2]
steps: 10000000
until_bar: {every: 500000, give_up: 5000000}
evals:
  - {sweep: CoMVelX}
variants:
  - {name: kl-0.02-init-pose, training.kl_target: 0.02, training.init_mean: pose}
