<!-- A TurtleBot-sized test robot: cylinder wheels on velocity servos, a ball caster behind,
     MuJoCo's default options (pyramidal cone, Euler at 2 ms). Every inertia comes from the geoms
     (MuJoCo computes them from size and mass) but the rotors', reflected as joint armature
     (0.01 kg m^2: it also keeps the explicit Euler step of the servos' kv stable, kv dt / J
     = 0.4). Written for ddxval's import tests. -->
<mujoco model="velocity_cylinders">
  <worldbody>
    <geom name="ground" type="plane" size="5 5 0.1"/>
    <body name="base" pos="0 0 0.033">
      <freejoint name="root"/>
      <!-- a 1.0 kg box 0.2 x 0.16 x 0.04 m whose centre sits 0.01 m behind and 0.03 m above
           the axle midpoint -->
      <geom name="plate" type="box" size="0.1 0.08 0.02" pos="-0.01 0 0.03" mass="1.0"/>
      <body name="wheel_l" pos="0 0.08 0">
        <joint name="wl" type="hinge" axis="0 1 0" armature="0.01"/>
        <geom name="wl" type="cylinder" size="0.033 0.009" zaxis="0 1 0" mass="0.05"/>
      </body>
      <body name="wheel_r" pos="0 -0.08 0">
        <joint name="wr" type="hinge" axis="0 1 0" armature="0.01"/>
        <geom name="wr" type="cylinder" size="0.033 0.009" zaxis="0 1 0" mass="0.05"/>
      </body>
      <!-- ball caster: a 0.01 m, 0.005 kg sphere on a ball joint, its bottom on the floor -->
      <body name="caster" pos="-0.09 0 -0.023">
        <joint name="caster" type="ball"/>
        <geom name="caster" type="sphere" size="0.01" mass="0.005"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vl" joint="wl" kv="2.0" ctrlrange="-6 6"/>
    <velocity name="vr" joint="wr" kv="2.0" ctrlrange="-6 6"/>
  </actuator>
</mujoco>
