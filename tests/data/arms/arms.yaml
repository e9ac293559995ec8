# Two arms on a ball: the smallest character (tests/test_characters.py's descriptor rules,
# tests/test_mjx_devices.py, benchmarks/mjx_devices.py).
name: arms
mjcf: arms.xml
root: root
joints:
- body: left_arm
  dofs:
    left_lift: -1
  torque_limit: 10
  kp: 20
  kv: 1
- body: right_arm
  dofs:
    right_lift: -1
  torque_limit: 10
  kp: 20
  kv: 1
  ranges:
    right_lift:
    - -60
    - 30
pairs:
  arms:
  - left_arm
  - right_arm
