# velocity-run-pushed — velocity-run (the seed's §5.2.2 speed slider) trained under
# random pushes, for issue 18's robustness measure (`anima eval RUN --push F`: F
# newtons for 0.1 s on the pelvis every 2 s, random horizontal directions; measured
# at 200, 400 and 600 N). Everything but the perturbations section is velocity-run's.
# The pushes: 100-400 N for 0.1-0.2 s, an impulse of 10-80 N·s on the 70 kg Walker
# (a change of 0.14-1.1 m/s in its centre of mass's velocity), which spans the
# measured 200-600 N x 0.1 s (20-60 N·s) without making every push the hardest one;
# on the pelvis, the body eval pushes (the root: the whole body's velocity, no
# spinning of a limb); every 2-4 s, so that a 10 s episode sees 2-4 pushes with time
# to recover between them, and the speed sweep is still tracked most of the time.
# No randomization: the measure is pushes alone, head to head with velocity-run.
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
perturbations:
  push:
    bodies: [pelvis]
    force: [100, 400]
    duration: [0.1, 0.2]
    interval: [2, 4]
training: {preset: fast}
