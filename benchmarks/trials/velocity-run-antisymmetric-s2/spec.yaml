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
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
training: {preset: fast}
