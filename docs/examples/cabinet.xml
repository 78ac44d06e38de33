<mujoco model="cabinet">
  <worldbody>
    <body>
      <body name="object">
        <geom name="roof" type="box" size="0.15 0.15 0.01" pos="0 0 0.24"/>
        <geom name="bottom" type="box" size="0.15 0.15 0.01" pos="0 0 0.01"/>
        <geom name="left" type="box" size="0.15 0.01 0.125" pos="0 0.14 0.125"/>
        <geom name="right" type="box" size="0.15 0.01 0.125" pos="0 -0.14 0.125"/>
        <geom name="back" type="box" size="0.01 0.15 0.125" pos="0.14 0 0.125"/>
        <body name="drawer" pos="0 0 0.07">
          <joint name="rail" type="slide" axis="-1 0 0" range="0 0.2" damping="1"/>
          <geom name="floor" type="box" size="0.13 0.12 0.005" pos="0 0 -0.04"/>
          <geom name="front" type="box" size="0.01 0.13 0.05" pos="-0.14 0 0"/>
          <geom name="post_l" type="box" size="0.015 0.006 0.006" pos="-0.165 0.06 0"/>
          <geom name="post_r" type="box" size="0.015 0.006 0.006" pos="-0.165 -0.06 0"/>
          <geom name="bar" type="capsule" size="0.008 0.07" pos="-0.185 0 0" quat="0.7071 0.7071 0 0"/>
          <site name="handle" pos="-0.185 0 0" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
