# Named poses for tests: DoF name -> degrees
lunge: {left_thigh_flex: -30, left_shin_flex: 40, right_thigh_flex: 20}
reach:
  left_upper_arm_flex: 90
  left_forearm_flex: 10
