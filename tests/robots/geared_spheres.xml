<!-- A Pioneer-sized test robot: sphere wheels behind 20:1 gears on torque motors, a rolling front
     caster, Newton with an elliptic cone at 1 ms. The chassis' centre of mass sits 0.05 m ahead
     of the axle, towards the caster, which so carries a share of the weight (with the caster
     behind, the chassis would tip forward over its wheels; and a centre of mass behind the axle
     makes a torque-driven turn unstable: its yaw rate feeds itself by m |d| v omega). Written
     for ddxval's import tests. -->
<mujoco model="geared_spheres">
  <option timestep="0.001" cone="elliptic" integrator="implicitfast"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1" friction="0.8 0.005 0.0001"/>
    <body name="chassis" pos="0 0 0.0975">
      <freejoint/>
      <inertial pos="0.05 0 0.05" mass="9.0" diaginertia="0.12 0.2 0.25"/>
      <geom name="hull" type="box" size="0.2 0.15 0.08" pos="0 0 0.1" contype="0" conaffinity="0"/>
      <body name="left" pos="0 0.165 0">
        <joint name="left_axle" type="hinge" axis="0 1 0" damping="0.01" armature="0.002"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.0012 0.0024 0.0012"/>
        <geom name="left_tyre" type="sphere" size="0.0975" friction="0.9 0.005 0.0001"/>
      </body>
      <body name="right" pos="0 -0.165 0">
        <joint name="right_axle" type="hinge" axis="0 1 0" damping="0.01" armature="0.002"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.0012 0.0024 0.0012"/>
        <geom name="right_tyre" type="sphere" size="0.0975" friction="0.9 0.005 0.0001"/>
      </body>
      <body name="front" pos="0.19 0 -0.0675">
        <joint name="front_ball" type="ball"/>
        <geom name="front_ball" type="sphere" size="0.03" mass="0.1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive_left" joint="left_axle" gear="20" ctrlrange="-0.5 0.5" ctrllimited="true"/>
    <motor name="drive_right" joint="right_axle" gear="20" ctrlrange="-0.5 0.5" ctrllimited="true"/>
  </actuator>
</mujoco>
