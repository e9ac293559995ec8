# biped-balanced-fading — issue 18 (locks that fade out): biped-balanced (the antisymmetric
# velocity run with the spine, chest and head rotation locked to the world) whose locks
# fade out in training, so that the run ends with no lock at all and the policy is
# evaluated, played and rendered without them (anima eval's default for a faded run).
# It is biped-balanced.yaml plus `lock_fade` and an explicit 5M-step run (biped-balanced
# trains the `fast` preset's steps or the --steps given; head to head, give both the same
# --steps).
#
# Why 1.5M -> 3.5M of 5M: biped-balanced meets its bar by about 3M decisions with the locks
# on, and a running gait appears within the first 1-1.5M; the first 1.5M train it as
# biped-balanced does. The strength then falls linearly over 2M decisions. A fading lock
# holds roughly as a spring of stiffness ~ s^2/(1 - s) times a full lock's (docs/using.md,
# lock_fade), so it stays near-rigid to about s = 0.5 (2.5M) and goes soft (comparable
# to the joints' own PD stiffness) below s = 0.1-0.2 (from about 3.1M): the hand-over
# happens in the fade's second half. The last 1.5M (30% of the run) train without any
# lock, time for the policy to stabilise the upper body itself before the run ends.
# A performance-driven alternative: lock_fade: {when: {term: CoMVelXError, satisfied: 0.5},
# over: 2000000, end: 3500000} (begins once half of an iteration's decisions track the
# speed within tol_min, 0.04 m/s; from 1.5M at the latest, so it still ends by 3.5M).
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
training: {preset: fast, steps: 5000000}
symmetry: {thighs: A, shins: A, feet: A, arms: A, forearms: A}
locks: {spine: [rotation], chest: [rotation], head: [rotation]}
lock_fade: {start: 1500000, end: 3500000}
