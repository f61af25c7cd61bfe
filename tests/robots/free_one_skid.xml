<!-- A small test robot on a free joint: sphere wheels behind 5:1 DC motors, one frictionless
     support sphere of the chassis ahead of the axle (condim 1 above the floor's by priority),
     the chassis' centre of mass 50 mm ahead of the axle, towards the caster, and 30 mm above it;
     Newton with an elliptic cone, RK4 at 1 ms. Written for ddxval's budget tests. -->
<mujoco model="free_one_skid">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4" cone="elliptic" solver="Newton"/>
  <default>
    <default class="tyre">
      <geom type="sphere" size="0.05" friction="0.8 0 0" condim="3" priority="1"
            solref="0.015 1"/>
      <joint type="hinge" axis="0 1 0" damping="0.01"/>
    </default>
    <default class="skid">
      <geom type="sphere" size="0.015" friction="0 0 0" condim="1" priority="2"
            solref="0.015 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.05">
      <freejoint/>
      <inertial pos="0.05 0 0.03" mass="3.5" diaginertia="0.015 0.02 0.03"/>
      <geom name="shell" type="box" size="0.14 0.09 0.03" pos="0 0 0.03" contype="0"
            conaffinity="0"/>
      <geom name="front_skid" class="skid" pos="0.12 0 -0.035"/>
      <body name="left_wheel" pos="0 0.13 0">
        <joint name="left_hinge" class="tyre"/>
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
        <geom name="left_tyre" class="tyre"/>
      </body>
      <body name="right_wheel" pos="0 -0.13 0">
        <joint name="right_hinge" class="tyre"/>
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
        <geom name="right_tyre" class="tyre"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <dcmotor name="left_motor" joint="left_hinge" gear="5" resistance="1.5" motorconst="0.04"
             inductance="0.002" armature="2e-5"/>
    <dcmotor name="right_motor" joint="right_hinge" gear="5" resistance="1.5" motorconst="0.04"
             inductance="0.002" armature="2e-5"/>
  </actuator>
</mujoco>
