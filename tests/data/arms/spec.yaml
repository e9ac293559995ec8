# The arms on MJX, a tiny learner: tests/test_mjx_devices.py trains it on one and on two
# devices; benchmarks/mjx_devices.py measures its throughput per device count.
character: arms.yaml
realtime_info:
- label: CoMVelX
  min: 0.0
  max: 1.0
  generation: random_at_episode_start
  error_reward:
    tol_min: 0.0
    tol_max: 1.0
    priority: 0.5
termination:
  head_below: null
  ground_contact: false
  max_seconds: 2.0
physics:
  backend: mjx
training:
  preset: fast
  envs: 32
  unroll: 8
  batch_size: 64
  hidden:
  - 16
  - 16
  epochs: 2
