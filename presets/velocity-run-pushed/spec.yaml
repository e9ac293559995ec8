character: walker
realtime_info:
- label: CoMVelX
  min: 0.0
  max: 3.0
  generation: sweep
  period_s: 10.0
  error_reward: {tol_min: 0.04, tol_max: 2.0, priority: 0.4}
rewards:
- {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
perturbations:
  push:
    force: [100.0, 400.0]
    duration: [0.1, 0.2]
    interval: [2.0, 4.0]
training: {preset: fast}
