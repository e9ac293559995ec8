# docs/benchmarks.md, "Time to skill": fast's KL target before (0.01) and after (0.02)
# the search of time-to-bar-screen.yaml, side by side on velocity-run's bar (every held
# speed 0..3 m/s within 0.4 m/s MAE, falls <= 1/3), three seeds each. Each trial trains
# for at most 10M decisions (its learning rate decays over them), is evaluated every
# 500k decisions (16 held speeds x 10 s), and stops at the first evaluation that meets
# the bar, or unmet at 5M. The table gives, per variant, the decisions and the training
# minutes to the bar. With the screen's runs, its kl-0.01 and kl-0.02 seed 0 go on here:
#   anima sweep benchmarks/sweeps/time-to-bar.yaml --runs runs/sweeps/time-to-bar/trials
spec: ../../presets/velocity-run.yaml
seeds: 3
steps: 10000000
until_bar: {every: 500000, give_up: 5000000}
evals:
  - {sweep: CoMVelX}
variants:
  - {name: kl-0.01, training.kl_target: 0.01}  # fast before the search
  - {name: kl-0.02, training.kl_target: 0.02}  # fast after it
