<!-- SLIDE task object (Bagaria et al. 2023, after Rosen et al. 2022), written from the task spec's geometry.
     Local frame: the task places the root with a -90 deg yaw, so local +y is world +x and local +x is world -y.
     All collision geoms are group 0; robosuite adds visual copies. Masses come from density 1000 kg/m^3. -->
<mujoco model="slide">
  <worldbody>
    <body>
      <body name="object">
        <geom name="base" type="box" size="0.05 0.2 0.0125" pos="0 0.1 0.0125" group="0" rgba="0.45 0.45 0.5 1"/>
        <geom name="rail1" type="box" size="0.0125 0.2 0.0125" pos="0.0375 0.1 0.0425" group="0" rgba="0.45 0.45 0.5 1"/>
        <geom name="rail2" type="box" size="0.0125 0.2 0.0125" pos="-0.0375 0.1 0.0425" group="0" rgba="0.45 0.45 0.5 1"/>
        <!-- The link origin is the slider block's centre; positive q moves it toward world -x. -->
        <body name="link" pos="0 0.2 0.0575">
          <joint name="slide" type="slide" axis="0 -1 0" range="0 0.4" limited="true" damping="1" frictionloss="0"/>
          <!-- 0.2 mm clearance to each rail. -->
          <geom name="slider" type="box" size="0.0248 0.05 0.0125" group="0" rgba="0.2 0.4 0.8 1"/>
          <geom name="grip" type="box" size="0.01 0.01 0.03" pos="0 0 0.04" group="0" rgba="0.2 0.4 0.8 1"/>
          <site name="handle" pos="0 0 0.05" size="0.01" rgba="0 0 1 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
