# quadruped-velocity-run: the velocity run (velocity-run.yaml) on dm_control's
# quadruped (anima/characters/dm_control): 107 kg, four legs of four hinges.
# Forward speed follows a slider over 0..2 m/s; it has no head role, so the
# upright term reads the torso's tilt (TorsoUpright) and the episode ends when
# anything but a toe touches the ground.
character: quadruped
scene: {type: flat}
initial_pose: stand
realtime_info:
  - label: CoMVelX
    min: 0.0
    max: 2.0
    generation: sweep
    period_s: 10.0
    error_reward: {tol_min: 0.04, tol_max: 2.0, priority: 0.4}
rewards:
  - {label: TorsoUpright, objective: maximize, tol_min: 0.0, tol_max: 1.0, priority: 0.1}
training: {preset: fast, steps: 3000000}
