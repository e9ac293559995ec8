# doors-fast — the doors preset (walls 40 m wide) at the reference run's CoMVelX
# tol_max 2.0 m/s (the first doors preset's speed) in place of the stairs run's 0.8:
# does a faster blind runner pass more openings? (docs/results.md, doors)
character: walker
scene: {type: doors, walls: 3, spacing: 4.0, start: 3.0, door_width: 1.0, wall_width: 40.0}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
termination: {max_seconds: 15.0}
training: {preset: fast}
