<!-- A lab test robot: DC motors on a planar base (slides x, y, z and a yaw hinge on a chain of
     bodies of 1e-9 kg), the chassis two welded bodies, default classes, no name says "wheel"; the
     right axle mirrored (its axis -y, so a positive voltage drives it backward). Written for
     ddxval's import tests. -->
<mujoco model="planar_dcmotors">
  <compiler angle="radian"/>
  <option timestep="0.0005" integrator="RK4" cone="elliptic" solver="Newton" iterations="50"/>
  <default>
    <default class="roller">
      <geom type="ellipsoid" size="0.04 0.01 0.04" mass="0.1" friction="0.7 0 0" condim="3"
            priority="1" solref="0.01 1"/>
      <joint type="hinge" damping="0.02"/>
    </default>
    <default class="drive">
      <dcmotor resistance="1.2" motorconst="0.05" inductance="0.003" armature="1e-5"/>
    </default>
  </default>
  <worldbody>
    <geom name="lab_floor" type="plane" size="3 3 0.1"/>
    <body name="px" pos="0 0 0.04">
      <joint name="px" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
      <body name="py">
        <joint name="py" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
        <body name="pz">
          <joint name="pz" type="slide" axis="0 0 1"/>
          <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
          <body name="deck">
            <joint name="turn" type="hinge" axis="0 0 1"/>
            <geom name="deck" type="box" size="0.12 0.1 0.01" pos="0.03 0 0.02" mass="2.0"/>
            <body name="battery" pos="-0.04 0 0.04">
              <geom name="battery" type="box" size="0.03 0.05 0.02" mass="0.8"/>
            </body>
            <body name="a" pos="0 0.11 0">
              <joint name="ja" class="roller" axis="0 1 0"/>
              <geom name="ra" class="roller"/>
            </body>
            <body name="b" pos="0 -0.11 0">
              <joint name="jb" class="roller" axis="0 -1 0"/>
              <geom name="rb" class="roller"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <dcmotor name="ma" class="drive" joint="ja" gear="5"/>
    <dcmotor name="mb" class="drive" joint="jb" gear="5"/>
  </actuator>
</mujoco>
