character: quadruped
realtime_info:
- label: CoMVelX
  min: 0.0
  max: 2.0
  generation: sweep
  period_s: 10.0
  error_reward: {tol_min: 0.04, tol_max: 2.0, priority: 0.4}
rewards:
- {label: TorsoUpright, objective: maximize, tol_min: 0.0, tol_max: 1.0, priority: 0.1}
termination: {head_below: null}
training: {preset: fast, steps: 3000000}
