# stairs-first — the stairs preset as first written (docs/results.md, stairs): a flight
# 4 m wide with a 4 m landing that ends in a drop. At 2.3 m/s a blind runner leaves
# that course within 10 s (off the side or the far end), which counted as falls in 71%
# of the episodes. presets/stairs.yaml has the same steps on a 40 m x 40 m course.
# stairs — the seed's §5.6.1, Figure 56: the reference run on stairs, CoMVelX
# tol_max 2 (seed units -> 0.8 m/s at 0.4 m per unit), every pair antisymmetric. Steps of 0.1 m
# rise and 0.4 m run, starting 2 m ahead.
character: walker
scene: {type: stairs, step_height: 0.1, step_depth: 0.4, steps: 10, start: 2.0}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 0.8, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
termination: {max_seconds: 15.0}
training: {preset: fast}
