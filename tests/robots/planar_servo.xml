<!-- A test robot for the budget's drives: velocity servos (kv 0.05 behind 2:1 gears) on a
     planar base (slides x, y, z and a yaw hinge, each on a body of 1e-9 kg), ellipsoid wheels,
     a battery behind the axle (the centre of mass off it), RK4 at 0.5 ms, elliptic cone. The
     servos' forcerange is wider than the test's commands need. Written for ddxval's budget
     tests. -->
<mujoco model="planar_servo">
  <compiler angle="radian"/>
  <option timestep="0.0005" integrator="RK4" cone="elliptic"/>
  <worldbody>
    <geom name="ground" type="plane" size="4 4 0.1"/>
    <body name="sx" pos="0 0 0.035">
      <joint name="sx" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
      <body name="sy">
        <joint name="sy" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
        <body name="sz">
          <joint name="sz" type="slide" axis="0 0 1"/>
          <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
          <body name="frame">
            <joint name="yaw" type="hinge" axis="0 0 1"/>
            <geom name="plate" type="box" size="0.09 0.07 0.01" pos="0.02 0 0.02" mass="1.6"/>
            <geom name="battery" type="box" size="0.025 0.04 0.015" pos="-0.07 0 0.045"
                  mass="0.6"/>
            <body name="hub_l" pos="0 0.09 0">
              <joint name="axle_l" type="hinge" axis="0 1 0" damping="0.01"/>
              <geom name="tyre_l" type="ellipsoid" size="0.035 0.012 0.035" mass="0.08"
                    friction="0.9 0 0" condim="3"/>
            </body>
            <body name="hub_r" pos="0 -0.09 0">
              <joint name="axle_r" type="hinge" axis="0 1 0" damping="0.01"/>
              <geom name="tyre_r" type="ellipsoid" size="0.035 0.012 0.035" mass="0.08"
                    friction="0.9 0 0" condim="3"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="servo_l" joint="axle_l" kv="0.05" gear="2" forcerange="-2 2"/>
    <velocity name="servo_r" joint="axle_r" kv="0.05" gear="2" forcerange="-2 2"/>
  </actuator>
</mujoco>
