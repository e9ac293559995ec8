<mujoco><worldbody><body name="root" pos="0 0 1"><freejoint/><geom size="0.1"/>
  <body name="left_arm" pos="0 0.2 0"><joint name="left_lift" axis="1 0 0" range="-30 60"/>
    <geom size="0.05" pos="0 0.1 0"/></body>
  <body name="right_arm" pos="0 -0.2 0"><joint name="right_lift" axis="1 0 0" range="-30 60"/>
    <geom size="0.05" pos="0 -0.1 0"/></body>
</body></worldbody></mujoco>
