# docs/benchmarks.md, "Time to skill": the screen before benchmarks/sweeps/time-to-bar.yaml.
# The goal is the bar within 2M decisions in every seed, so a candidate whose seed 0
# has not met it by 2M is out. Each trial is the start of time-to-bar.yaml's trial of
# the same name (the same spec, steps and evaluations; the learning rate decays over
# 10M): with the same --runs, time-to-bar.yaml, its ruled-out variants taken out,
# continues the survivors' seed 0 and trains their seeds 1 and 2 beside today's fast.
#   anima sweep benchmarks/sweeps/time-to-bar-screen.yaml --runs runs/sweeps/time-to-bar/trials
name: time-to-bar-screen
spec: ../../presets/velocity-run.yaml
seeds: [0]
steps: 10000000
until_bar: {every: 500000, give_up: 2000000}
evals:
  - {sweep: CoMVelX}
variants:
  - {name: std-0.3, training.init_std: 0.3}
  - {name: std-0.2, training.init_std: 0.2}
  - {name: fast, training.preset: fast}
  - {name: batch-1024, training.batch_size: 1024}
  - {name: unroll-16, training.unroll: 16}
  - {name: envs-128, training.envs: 128, training.batch_size: 512}
  - {name: kl-0.02, training.kl_target: 0.02}
  - {name: gamma-0.99, training.gamma: 0.99}
  - {name: kl-0.04, training.kl_target: 0.04}
  - {name: kl-0.03, training.kl_target: 0.03}
  - {name: entropy-0.005, training.entropy_coef: 0.005}
  - {name: lambda-0.9, training.gae_lambda: 0.9}
  - {name: hidden-128, training.hidden: [128, 128]}
  - {name: epochs-2, training.epochs: 2}
  - {name: no-normalize, training.normalize: false}
