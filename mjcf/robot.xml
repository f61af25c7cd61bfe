<!--
  ddxval MuJoCo twin: the differential-drive robot of Joshi et al., "Bond Graph Modeling and
  Simulation of a Differential Drive Mobile Robot", Sect. 4, at the paper's parameters.

  Loads on its own:  python -m mujoco.viewer --mjcf=mjcf/robot.xml
  mjcf/build.py starts from this file and, through MjSpec, overwrites every number marked
  [built] from ddxval.parameters.RobotParameters and ddxval.scenario.MujocoOptions, so the file is
  a readable default, never a second parameter source.

  Where the numbers come from (SI units):
    paper       L = 0.05 H, R = 0.5 ohm, k = 0.1 N m/A, J = 0.2 kg m^2, B = 0.1 N m s/rad,
                r = 0.05 m, mu = 0.6, m = 5 kg, l = 0.15 m, Iz = 1.5 kg m^2.
    our choice  wheel mass 0.2 kg each (thin disc, 0.02 m wide: spin inertia m_w r^2/2 =
                2.5e-4 kg m^2, diameter inertia m_w (3 r^2 + w^2)/12 = 1.3167e-4 kg m^2).
    derived     chassis mass m - 2 m_w = 4.6 kg; chassis yaw inertia
                Iz - 2 (1.3167e-4 + m_w l^2) = 1.4907367 kg m^2, so the robot's total yaw inertia
                about its centre of mass (the axle midpoint) is Iz; chassis roll and pitch
                inertia 0.6 of its yaw inertia (a flat plate; only the free variant feels them);
                motor armature J - 2.5e-4 = 0.19975 kg m^2, so rotor plus wheel spin inertia is J.

  Frames: +x forward, +y left, +z up. Wheel 1 (left) sits at y = +l, wheel 2 (right) at y = -l;
  both hinge axes are +y, so a positive wheel speed drives the robot forward.
  Chassis joints: the paper's planar robot (slides x, y, z and a yaw hinge; no roll or pitch,
  so each wheel carries m g / 2). build.py swaps them for a free joint plus casters on request.
-->
<mujoco model="ddxval_robot">
  <compiler angle="radian" autolimits="true"/>

  <!-- [built] timestep, integrator, cone, impratio, noslip_iterations, tolerance; energy on for the
       energy balance (MuJoCo's kinetic energy includes the rotor armature). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="1"
          noslip_iterations="0" gravity="0 0 -9.81">
    <flag energy="enable"/>
  </option>

  <default>
    <!-- Wheel-ground contact: sliding friction only (condim 3), mu [built]. priority 1 makes the
         wheel's friction the contact's, whatever the floor says. -->
    <default class="wheel">
      <geom type="sphere" size="0.05" condim="3" priority="1" friction="0.6 0 0"
            solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2" rgba="0.15 0.15 0.15 1"/>
      <joint type="hinge" axis="0 1 0" damping="0" armature="0"/>
    </default>
    <!-- Passive casters (free variant only): frictionless (condim 1, priority 1). -->
    <default class="caster">
      <geom type="sphere" size="0.02" condim="1" priority="1" friction="0 0 0"
            solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2" rgba="0.6 0.6 0.6 1"/>
    </default>
    <!-- Geometry that only shows: no collisions, no mass (bodies carry explicit inertials). -->
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <!-- Paper's DC motor: R, k, L [built]; B as actuator damping, J minus the wheel's own spin
         inertia as armature [built]; the control is the terminal voltage in volts. -->
    <default class="motor">
      <dcmotor resistance="0.5" motorconst="0.1" inductance="0.05" damping="0.1"
               armature="0.19975"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" friction="0.6 0 0" rgba="0.8 0.85 0.8 1"/>

    <!-- Chassis frame origin = axle midpoint = centre of mass, at wheel-centre height r. -->
    <body name="chassis" pos="0 0 0.05">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="4.6" diaginertia="0.89444202 0.89444202 1.4907367"/>
      <geom name="body_shape" class="visual" type="box" size="0.12 0.11 0.02" pos="0 0 0.03"
            rgba="0.2 0.4 0.8 1"/>
      <geom name="nose" class="visual" type="box" size="0.02 0.02 0.005" pos="0.12 0 0.055"
            rgba="0.9 0.3 0.2 1"/>

      <!-- Wheel 1, left: y = +l [built]. -->
      <body name="wheel_left" pos="0 0.15 0">
        <joint name="wheel_left" class="wheel"/>
        <inertial pos="0 0 0" mass="0.2" diaginertia="1.3167e-4 2.5e-4 1.3167e-4"/>
        <geom name="wheel_left" class="wheel"/>
      </body>
      <!-- Wheel 2, right: y = -l [built]. -->
      <body name="wheel_right" pos="0 -0.15 0">
        <joint name="wheel_right" class="wheel"/>
        <inertial pos="0 0 0" mass="0.2" diaginertia="1.3167e-4 2.5e-4 1.3167e-4"/>
        <geom name="wheel_right" class="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <dcmotor name="motor_left" class="motor" joint="wheel_left"/>
    <dcmotor name="motor_right" class="motor" joint="wheel_right"/>
  </actuator>

  <sensor>
    <!-- Net ground force on each wheel, world frame (reduce="netforce"), and the deepest
         penetration (reduce="mindist"): what the soft contact does to the wheel. -->
    <contact name="force_left" geom1="floor" geom2="wheel_left" reduce="netforce"
             data="found force"/>
    <contact name="force_right" geom1="floor" geom2="wheel_right" reduce="netforce"
             data="found force"/>
    <contact name="dist_left" geom1="floor" geom2="wheel_left" reduce="mindist" data="dist"/>
    <contact name="dist_right" geom1="floor" geom2="wheel_right" reduce="mindist" data="dist"/>
  </sensor>
</mujoco>
