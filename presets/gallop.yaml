# gallop — the seed's §5.4.3, Figures 49-51: the reference run (§5.2.1) with thighs antisymmetric, shins, arms and forearms symmetric: the gallop.
# Gaits come from the symmetry alone; rewards are reference-run's (scaled by 0.4 m per unit).
character: walker
scene: {type: flat}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
training: {preset: fast}
symmetry: {thighs: A, shins: S, feet: none, arms: S, forearms: S}
