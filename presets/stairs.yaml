# stairs — the seed's §5.6.1, Figure 56: the reference run on stairs, CoMVelX
# tol_max 2 (seed units -> 0.8 m/s at 0.4 m per unit), every pair antisymmetric. Steps of 0.1 m
# rise and 0.4 m run, starting 2 m ahead, 40 m wide, then a 40 m landing: a course a
# blind runner does not leave in an episode (the first, 4 m x 4 m, is
# benchmarks/variants/stairs-first.yaml; most of its "falls" were runs off its edge).
character: walker
scene: {type: stairs, step_height: 0.1, step_depth: 0.4, steps: 10, start: 2.0, width: 40.0, landing: 40.0}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 0.8, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
termination: {max_seconds: 15.0}
training: {preset: fast}
