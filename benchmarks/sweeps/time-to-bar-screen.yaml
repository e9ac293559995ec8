# docs/benchmarks.md, "Time to skill": the screen of learner settings for the least
# training time to velocity-run's bar (every held speed 0..3 m/s within 0.4 m/s MAE,
# falls <= 1/3). The goal is the bar within 2M decisions in every seed, so a candidate
# whose seed 0 has not met it by 2M is out. Each trial's learning rate decays over 10M
# decisions, as in time-to-bar.yaml, so a screened trial is the start of the longer
# measurement of the same settings. Evaluated every 500k decisions (16 held speeds x 10 s).
#   anima sweep benchmarks/sweeps/time-to-bar-screen.yaml --runs runs/sweeps/time-to-bar/trials
# Run 2026-12-22: no candidate met the bar by 2M; kl-0.02 came nearest, met it at 2.5M
# in three seeds (time-to-bar.yaml) and became fast's KL target. The candidates after
# the fourteen one-change ones build on kl-0.02 (but for the fixed learning rates and
# kl-0.025, which change the step size alone); none met the bar by 2M either.
name: time-to-bar-screen
spec: ../../presets/velocity-run.yaml
seeds: [0]
steps: 10000000
until_bar: {every: 500000, give_up: 2000000}
evals:
  - {sweep: CoMVelX}
# every candidate is one change of fast as it was screened: 2x256, 64 x 32, minibatch
# 256, 4 epochs, lr 1e-3 adapted to a KL target of 0.01
set: {training.kl_target: 0.01}
variants:
  - {name: kl-0.01, training.kl_target: 0.01}  # fast as it was
  # less exploration noise: the untrained policy's spread 0.3 or 0.2 (fast's is 0.61 of
  # the action range's half-width); less noise, fewer falls while it learns to balance
  - {name: std-0.3, training.init_std: 0.3}
  - {name: std-0.2, training.init_std: 0.2}
  # larger minibatches: 2 Adam steps an epoch, not 8, so the adaptive learning rate
  # settles higher for the same change of the policy
  - {name: batch-1024, training.batch_size: 1024}
  # twice the iterations for the same learner work per decision: 64 x 16 = 1,024
  # decisions an iteration, 4 minibatches of 256; the adaptive learning rate bounds each
  # iteration's change of the policy, so more iterations may learn faster per decision
  - {name: unroll-16, training.unroll: 16}
  # twice the characters (128 x 32 = 4,096 decisions an iteration, 8 minibatches of 512)
  - {name: envs-128, training.envs: 128, training.batch_size: 512}
  # a larger step: the adaptive learning rate's target KL doubled, tripled, quadrupled
  # (it settles near 3e-5 at 0.01 on velocity-run, near 7.5e-5 at 0.02)
  - {name: kl-0.02, training.kl_target: 0.02}
  - {name: kl-0.03, training.kl_target: 0.03}
  - {name: kl-0.04, training.kl_target: 0.04}
  # a longer horizon: 0.99 (about 2.5 s at 40 Hz) in place of 0.97
  - {name: gamma-0.99, training.gamma: 0.99}
  # an entropy bonus: ML-Agents' beta (fast has none), exploration kept up longer
  - {name: entropy-0.005, training.entropy_coef: 0.005}
  # shorter advantage traces: lambda 0.9 in place of 0.95, less variance, more bias
  - {name: lambda-0.9, training.gae_lambda: 0.9}
  # a smaller net: 2x128, a cheaper update per decision
  - {name: hidden-128, training.hidden: [128, 128]}
  # half the learner's time per iteration: 2 passes over each rollout, not 4
  - {name: epochs-2, training.epochs: 2}
  # raw observations: no running normalization
  - {name: no-normalize, training.normalize: false}
  # kl-0.02 with the changes that lengthened the training episodes most
  - {name: kl-0.02-gamma-0.99, training.kl_target: 0.02, training.gamma: 0.99}
  - {name: kl-0.02-envs-128, training.kl_target: 0.02, training.envs: 128, training.batch_size: 512}
  # kl-0.02 with the two other candidates whose worst held speed was nearest at 2M
  - {name: kl-0.02-std-0.3, training.kl_target: 0.02, training.init_std: 0.3}
  - {name: kl-0.02-entropy-0.005, training.kl_target: 0.02, training.entropy_coef: 0.005}
  # a wider clip: at kl_target 0.02 a third of the ratios were clipped at 0.2
  - {name: kl-0.02-clip-0.3, training.kl_target: 0.02, training.clip_epsilon: 0.3}
  - {name: kl-0.03-clip-0.3, training.kl_target: 0.03, training.clip_epsilon: 0.3}
  # kl-0.02 with the directions the one-change screen pointed to: a shorter horizon
  # (gamma 0.99 was worse than 0.97) and longer advantage traces (lambda 0.9 was worse)
  - {name: kl-0.02-gamma-0.95, training.kl_target: 0.02, training.gamma: 0.95}
  - {name: kl-0.02-lambda-0.98, training.kl_target: 0.02, training.gae_lambda: 0.98}
  # kl-0.02 with the plain squared-error value loss: clipped, a state's value moves at
  # most 0.2 an iteration, and velocity-run's values grow to about 10
  - {name: kl-0.02-no-clip-value, training.kl_target: 0.02, training.clip_value: false}
  # kl-0.02 with the untrained policy holding the initial pose (init_mean: pose), not
  # collapsing from mid-range targets within a second
  - {name: kl-0.02-init-pose, training.kl_target: 0.02, training.init_mean: pose}
  # kl-0.02-init-pose, which fell least at 2M, with a smaller spread or a larger step
  - {name: kl-0.02-init-pose-std-0.4, training.kl_target: 0.02, training.init_mean: pose, training.init_std: 0.4}
  - {name: kl-0.03-init-pose, training.kl_target: 0.03, training.init_mean: pose}
  # kl-0.02 with twice the Adam steps per decision: minibatches of 128 (16 an epoch, the
  # same arithmetic), or 8 epochs (twice the learner's time)
  - {name: kl-0.02-batch-128, training.kl_target: 0.02, training.batch_size: 128}
  - {name: kl-0.02-epochs-8, training.kl_target: 0.02, training.epochs: 8}
  # twice the characters (4,096 decisions an iteration, minibatches of 512) with a larger
  # step, and with the untrained policy holding the initial pose
  - {name: kl-0.03-envs-128, training.kl_target: 0.03, training.envs: 128, training.batch_size: 512}
  - {name: kl-0.02-envs-128-init-pose, training.kl_target: 0.02, training.envs: 128, training.batch_size: 512, training.init_mean: pose}
  # kl-0.02 with a deeper net (3x256), and with unrolls of 64 steps (4,096 decisions an
  # iteration from the same 64 characters, 16 minibatches of 256)
  - {name: kl-0.02-hidden-3x256, training.kl_target: 0.02, training.hidden: [256, 256, 256]}
  - {name: kl-0.02-unroll-64, training.kl_target: 0.02, training.unroll: 64}
  # the step size fixed (no KL adaptation), decaying linearly over the 10M: 1e-4, near
  # where kl-0.02's adaptive rate settled (7.5e-5), and 3e-4, ML-Agents' and the seed's
  - {name: lr-1e-4, training.kl_target: 0, training.learning_rate: 0.0001}
  - {name: lr-3e-4, training.kl_target: 0, training.learning_rate: 0.0003}
  # between the KL targets that came nearest (0.02) and the next (0.03)
  - {name: kl-0.025, training.kl_target: 0.025}
  # kl-0.02 with a wider net: 2x512
  - {name: kl-0.02-hidden-512, training.kl_target: 0.02, training.hidden: [512, 512]}
