# biped-free-knees — presets/biped.yaml with the knees (shins) free instead of antisymmetric,
# to test the seed's §5.4.1 remark that the knees' antisymmetry is what makes the legs
# alternate (docs/results.md, biped). Everything else, rewards included, is biped's.
character: walker
scene: {type: flat}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
training: {preset: fast}
symmetry: {thighs: A, shins: none, feet: A, arms: A, forearms: A}
