# biped-balanced — the seed's §5.5.1, Figures 52-53: the velocity run with the symmetry of the
# biped preset and the spine, chest and head rotation locked to the world
# (artificial balance: steadier runs, tighter tracking). A lock holds the body's
# orientation in the initial pose; the seed used a forward-leaning running pose
# (its Figure 28). We start from `stand`, so that the preset differs from its free
# version only by the locks (biped-balanced is velocity-run-antisymmetric plus the
# locks), which makes the seed's claim a clean head-to-head (docs/results.md).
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
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
locks: {spine: [rotation], chest: [rotation], head: [rotation]}
