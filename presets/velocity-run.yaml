# velocity-run — the seed's §5.2.2, Figures 32-33: forward speed follows a slider.
# The seed swept CoMVelX over [0, 7] Walker units/s; we sweep 0..3 m/s (the
# experiments issue's bar). Its error term used tol 0.1..5 p 0.4 (scaled:
# 0.04..2.0 m/s). The head term is the reference run's. No reward is put on
# CoMVelX itself: a reward on the steered label fights the target (§5.2.2).
character: walker
scene: {type: flat}
initial_pose: stand
realtime_info:
  - label: CoMVelX
    min: 0.0
    max: 3.0
    generation: sweep
    period_s: 10.0
    error_reward: {tol_min: 0.04, tol_max: 2.0, priority: 0.4}
rewards:
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
training: {preset: fast}
