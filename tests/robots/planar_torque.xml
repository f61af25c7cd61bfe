<!-- A test robot for the budget's drives: torque motors behind 10:1 gears on a planar base
     (slides x, y, z and a yaw hinge, each on a body of 1e-9 kg), sphere wheels, the centre of
     mass on the axle, RK4 at 1 ms, elliptic cone. Written for ddxval's budget tests. -->
<mujoco model="planar_torque">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4" cone="elliptic"/>
  <worldbody>
    <geom name="ground" type="plane" size="4 4 0.1"/>
    <body name="sx" pos="0 0 0.05">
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
            <geom name="plate" type="box" size="0.1 0.08 0.012" pos="0 0 0.03" mass="2.5"/>
            <body name="hub_l" pos="0 0.1 0">
              <joint name="axle_l" type="hinge" axis="0 1 0" damping="0.01" armature="2e-5"/>
              <geom name="tyre_l" type="sphere" size="0.05" mass="0.15" friction="0.8 0 0"
                    condim="3"/>
            </body>
            <body name="hub_r" pos="0 -0.1 0">
              <joint name="axle_r" type="hinge" axis="0 1 0" damping="0.01" armature="2e-5"/>
              <geom name="tyre_r" type="sphere" size="0.05" mass="0.15" friction="0.8 0 0"
                    condim="3"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive_l" joint="axle_l" gear="10" ctrlrange="-0.05 0.05"/>
    <motor name="drive_r" joint="axle_r" gear="10" ctrlrange="-0.05 0.05"/>
  </actuator>
</mujoco>
