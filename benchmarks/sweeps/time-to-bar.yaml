# docs/benchmarks.md, "Time to skill": which learner settings meet velocity-run's bar
# (every held speed 0..3 m/s within 0.4 m/s MAE, falls <= 1/3) in the least training
# time. Each trial trains for at most 10M decisions (its learning rate decays over
# them) and is evaluated every 500k decisions (16 held speeds x 10 s); it stops at the
# first evaluation that meets the bar. The table gives, per variant, the decisions and
# the training minutes to the bar over three seeds. Not run in full (hours on 2 cores).
# time-to-bar-screen.yaml first rules out the candidates whose seed 0 misses the bar
# by 2M decisions (the goal's limit); take those out below, then, with the same runs:
#   anima sweep benchmarks/sweeps/time-to-bar.yaml --runs runs/sweeps/time-to-bar/trials
# The screen of 2026-12-22 ruled out every candidate (docs/benchmarks.md, "Time to skill").
spec: ../../presets/velocity-run.yaml
seeds: 3
steps: 10000000
until_bar: {every: 500000}
evals:
  - {sweep: CoMVelX}
variants:
  # today's settings: fast (2x256, 64 x 32, minibatch 256, 4 epochs, lr 1e-3, kl_target 0.01)
  - {name: fast, training.preset: fast}
  # less exploration noise: the untrained policy's spread 0.3 or 0.2 (fast's is 0.61 of
  # the action range's half-width); less noise, fewer falls while it learns to balance
  - {name: std-0.3, training.init_std: 0.3}
  - {name: std-0.2, training.init_std: 0.2}
  # a larger step: the adaptive learning rate's target KL doubled, tripled, quadrupled
  # (it settles near 3e-5 at 0.01 on velocity-run, near 7.5e-5 at 0.02)
  - {name: kl-0.02, training.kl_target: 0.02}
  - {name: kl-0.03, training.kl_target: 0.03}
  - {name: kl-0.04, training.kl_target: 0.04}
  # half the learner's time per iteration: 2 passes over each rollout, not 4
  - {name: epochs-2, training.epochs: 2}
  # twice the characters (128 x 32 = 4,096 decisions an iteration, 8 minibatches of 512)
  - {name: envs-128, training.envs: 128, training.batch_size: 512}
  # a smaller net: 2x128, a cheaper update per decision
  - {name: hidden-128, training.hidden: [128, 128]}
  # larger minibatches: 2 Adam steps an epoch, not 8, so the adaptive learning rate
  # settles higher for the same change of the policy
  - {name: batch-1024, training.batch_size: 1024}
  # twice the iterations for the same learner work per decision: 64 x 16 = 1,024
  # decisions an iteration, 4 minibatches of 256; the adaptive learning rate bounds each
  # iteration's change of the policy, so more iterations may learn faster per decision
  - {name: unroll-16, training.unroll: 16}
  # a longer horizon: 0.99 (about 2.5 s at 40 Hz) in place of 0.97
  - {name: gamma-0.99, training.gamma: 0.99}
  # an entropy bonus: ML-Agents' beta (fast has none), exploration kept up longer
  - {name: entropy-0.005, training.entropy_coef: 0.005}
  # shorter advantage traces: lambda 0.9 in place of 0.95, less variance, more bias
  - {name: lambda-0.9, training.gae_lambda: 0.9}
  # raw observations: no running normalization
  - {name: no-normalize, training.normalize: false}
