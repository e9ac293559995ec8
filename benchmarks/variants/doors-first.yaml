# doors-first — the doors preset as first written (docs/results.md, doors): the
# reference run's CoMVelX tol_max 2.0 m/s (5 seed units). It runs at 1.9 m/s and
# passes 1.04 openings at 10M decisions. presets/doors.yaml takes the stairs run's
# tol_max 2 seed units (0.8 m/s), as the seed's §5.6.2 repeats §5.6.1 "da mesma forma".
# doors — the seed's §5.6.2, Figure 57: the reference run through walls with
# door openings (1 m wide, every 4 m, the first 3 m ahead); every pair
# antisymmetric as in the stairs run.
character: walker
scene: {type: doors, walls: 3, spacing: 4.0, start: 3.0, door_width: 1.0}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
termination: {max_seconds: 15.0}
training: {preset: fast}
