<!-- LEVER task object (Bagaria et al. 2023, after Rosen et al. 2022), written from the task spec's geometry.
     Local frame: the task places the root with a -90 deg yaw, so local +y is world +x and local +x is world -y.
     All collision geoms are group 0; robosuite adds visual copies. Masses come from density 1000 kg/m^3. -->
<mujoco model="lever">
  <worldbody>
    <body>
      <body name="object">
        <!-- Fixed base 0.2 x 0.2 x 0.1, its top 0.2 m above the table top. -->
        <geom name="base" type="box" size="0.1 0.1 0.05" pos="0 0 -0.05" group="0" rgba="0.45 0.45 0.5 1"/>
        <!-- Two supports that hold the pivot with zero clearance. -->
        <geom name="support1" type="box" size="0.025 0.075 0.025" pos="0.04 0 0.025" group="0" rgba="0.45 0.45 0.5 1"/>
        <geom name="support2" type="box" size="0.025 0.075 0.025" pos="-0.04 0 0.025" group="0" rgba="0.45 0.45 0.5 1"/>
        <!-- The link origin is the pivot; positive q lifts the free end against gravity. -->
        <body name="link" pos="0 0 0.025">
          <joint name="hinge" type="hinge" axis="1 0 0" range="0 1.75" limited="true" damping="0" frictionloss="0" armature="0"/>
          <geom name="pivot" type="cylinder" fromto="0 0 0 0 0.15 0" size="0.015" margin="0.001" group="0" rgba="0.8 0.3 0.2 1"/>
          <geom name="lever" type="box" size="0.015 0.075 0.015" pos="0 0.225 0" margin="0.001" group="0" rgba="0.8 0.3 0.2 1"/>
          <site name="handle" pos="0 0.25 0" size="0.01" rgba="0 0 1 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
