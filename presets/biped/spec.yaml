character: walker
rewards:
- {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
- {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
training: {preset: fast}
