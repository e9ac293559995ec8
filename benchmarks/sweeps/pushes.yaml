# docs/results.md, "pushes": velocity-run against velocity-run-pushed (trained under
# random pushes), three seeds each at 6M decisions. Each run is evaluated over 16 held
# speeds, then under 0, 200, 400, 600 and 1,000 N pushes of 0.1 s on the pelvis every 2 s
# (`anima eval --push F --push-duration 0.1`): the fall rate under pushes (0 N: the same
# episodes and targets unpushed, the baseline the pushes add to; 1,000 N: between 600 N,
# where the shipped velocity-run falls in 12.5% of its episodes, and 1,500 N, 97%, docs/using.md).
#   anima sweep benchmarks/sweeps/pushes.yaml [--runs runs/results/compare]
specs: [../../presets/velocity-run.yaml, ../../presets/velocity-run-pushed.yaml]
seeds: 3
steps: 6000000
evals:
  - {sweep: CoMVelX}
  - {push: 0, push_duration: 0.1}
  - {push: 200, push_duration: 0.1}
  - {push: 400, push_duration: 0.1}
  - {push: 600, push_duration: 0.1}
  - {push: 1000, push_duration: 0.1}
