# reference-run — the seed's §5.2.1, Figures 30-31: ML-Agents' Walker run in the
# conditional-reward format. Seed values are in Unity Walker units (the Walker's
# pelvis stands at about 2.5 units, the top of the seed's squat range; ours at
# 1.0 m): lengths and speeds are scaled by 0.4 m per unit. Maximize CoMVelX
# (seed 0..5, p 0.4 -> 0..2.0 m/s) and HeadHeightRelFeet (seed 0..5, p 0.1 ->
# 0..2.0 m: above our head's 1.6 m, so never satisfied:
# it keeps guiding with a low priority, as the seed intends).
character: walker
scene: {type: flat}
initial_pose: stand
rewards:
  - {label: CoMVelX, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.4}
  - {label: HeadHeightRelFeet, objective: maximize, tol_min: 0.0, tol_max: 2.0, priority: 0.1}
training: {preset: fast}
