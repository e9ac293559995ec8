# doors — the seed's §5.6.2, Figure 57: the reference run through walls with
# door openings (1 m wide, every 4 m, the first 3 m ahead), set up "da mesma forma"
# as the stairs run (§5.6.1): CoMVelX tol_max 2 (seed units -> 0.8 m/s at 0.4 m per
# unit) and every pair antisymmetric. (The first doors preset kept the reference
# run's 2.0 m/s: benchmarks/variants/doors-first.yaml.) The walls are 40 m wide, so
# that the only way on is through the openings (with 6 m walls the runner learned
# to go around them: benchmarks/variants/doors-short-walls.yaml).
character: walker
scene: {type: doors, walls: 3, spacing: 4.0, start: 3.0, door_width: 1.0, wall_width: 40.0}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 0.8, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
termination: {max_seconds: 15.0}
training: {preset: fast}
