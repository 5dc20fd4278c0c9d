<!--
  BioRob-like elastic 4-joint arm holding a putter (docs/arm.md §1).

  Read by both engines: Rust `biorob-sim` (through rapier3d-mjcf, multibody
  path) and Python `mujoco` (tests/python). Every physical number of the
  simulation lives in this file.

  Structure of joint i: a rotor body turned by hinge `motor<i>` (angle theta_i,
  reflected rotor inertia = `armature`, motor viscous friction = `damping`,
  Coulomb friction = `frictionloss`, motor-side hard stops = `range`), then the
  link body turned relative to the rotor by hinge `spring<i>` (deflection
  phi_i = q_i - theta_i; series spring `stiffness` k_i integrated implicitly,
  spring damping `damping`, deflection stops `range`). The link-side end
  stops are the fixed tendons q<i> below. The link angle is
  q_i = theta_i + phi_i and the spring torque on the link is k_i (theta_i - q_i).
  Joint 1 yaws about +z, joints 2-4 pitch about +y. With all angles zero the
  column (link 1) points up and links 2-4 plus the putter point along +x; a
  positive pitch lowers the distal links. Rotor bodies carry no mass: the
  rotor inertia is the armature, the rotor mass is part of the link mass.
  Each rotor body carries a negligible placeholder inertial (1e-4 kg) only
  because MuJoCo requires moving bodies to have mass.

  Actuators: one torque motor per rotor joint, saturated at the joint's max
  torque (`ctrlrange`, N m).

  <custom> holds the penalty constants of the link stops in biorob-sim
  (link_stop_stiffness, link_stop_damping; see <tendon>) and what the
  controller knows (its own estimates, which may differ from the simulated
  truth above) and its gains and rates:
    ctrl_rate_hz, sensor_rate_hz   control loop and sensor/log rates
    kp_motor, kd_motor             PD on the motor angle (N m/rad, N m s/rad)
    kp_link, kd_link               PD on the link angle (N m/rad, N m s/rad)
    est_spring_stiffness           k_i used for the spring pre-deflection g/k
    est_stiction                   tau_s,i, stiction feed-forward (N m)
    stiction_deadband              |qdot_des| below this counts as 0 in sign()
    est_body_mass                  masses of the bodies named in
                                   est_body_names, used with this file's
                                   centres of mass for the gravity estimate
    q_min, q_max                   link-angle range (rad); the controller
                                   clamps desired link angles into it
  and the putting task's ball and hole (ball_*, hole_*; the geom
  `putter_head` is the face that strikes the ball).
  The estimates are deliberately a few percent off the truth, as identified
  parameters would be.
-->
<mujoco model="biorob_putter">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>

  <worldbody>
    <body name="rotor1" pos="0 0 1.3">
      <joint name="motor1" type="hinge" axis="0 0 1" armature="0.01" damping="0.05" frictionloss="0.2" range="-2.9 2.9"/>
      <inertial pos="0 0 0" mass="1e-4" diaginertia="1e-8 1e-8 1e-8"/>
      <body name="link1">
        <joint name="spring1" type="hinge" axis="0 0 1" stiffness="60" damping="0.5" range="-0.6 0.6"/>
        <inertial pos="0 0 0.05" mass="0.60" diaginertia="0.0005 0.0005 0.00027"/>
        <body name="rotor2" pos="0 0 0.10">
          <joint name="motor2" type="hinge" axis="0 1 0" armature="0.01" damping="0.05" frictionloss="0.2" range="-1.7 1.7"/>
          <inertial pos="0 0 0" mass="1e-4" diaginertia="1e-8 1e-8 1e-8"/>
          <body name="link2">
            <joint name="spring2" type="hinge" axis="0 1 0" stiffness="60" damping="0.5" range="-0.6 0.6"/>
            <inertial pos="0.15 0 0" mass="0.50" diaginertia="0.00016 0.00375 0.00375"/>
            <body name="rotor3" pos="0.30 0 0">
              <joint name="motor3" type="hinge" axis="0 1 0" armature="0.01" damping="0.05" frictionloss="0.2" range="-2.4 2.4"/>
              <inertial pos="0 0 0" mass="1e-4" diaginertia="1e-8 1e-8 1e-8"/>
              <body name="link3">
                <joint name="spring3" type="hinge" axis="0 1 0" stiffness="30" damping="0.5" range="-0.6 0.6"/>
                <inertial pos="0.15 0 0" mass="0.35" diaginertia="0.0001 0.002625 0.002625"/>
                <body name="rotor4" pos="0.30 0 0">
                  <joint name="motor4" type="hinge" axis="0 1 0" armature="0.01" damping="0.05" frictionloss="0.2" range="-1.9 1.9"/>
                  <inertial pos="0 0 0" mass="1e-4" diaginertia="1e-8 1e-8 1e-8"/>
                  <body name="link4">
                    <joint name="spring4" type="hinge" axis="0 1 0" stiffness="10" damping="0.5" range="-0.6 0.6"/>
                    <inertial pos="0.075 0 0" mass="0.25" diaginertia="0.00005 0.00046875 0.00046875"/>
                    <!-- putter: 0.30 kg, 0.80 m shaft, 0.25 kg of it in the head at the tip -->
                    <body name="putter_shaft" pos="0.15 0 0">
                      <inertial pos="0.4 0 0" mass="0.05" diaginertia="0.000001 0.0026667 0.0026667"/>
                      <body name="putter_head" pos="0.8 0 0">
                        <inertial pos="0 0 0" mass="0.25" diaginertia="0.00004 0.00023 0.00023"/>
                        <!-- the head's face: a box reaching 55 mm down the shaft, 30 mm thick
                             along the swing (y), 100 mm toe to heel; it touches only the golf
                             ball (docs/arm.md §5), friction = putter-ball sliding friction -->
                        <geom name="putter_head" type="box" pos="0.03 0 0" size="0.025 0.015 0.05" friction="0.3"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Link-side end stops (the joint ranges of docs/arm.md §1): the link
       angle q_i = motor<i> + spring<i> is limited through a fixed tendon.
       MuJoCo applies it as its (soft) tendon limit; biorob-sim, whose Rapier
       multibody cannot limit a sum of two joint coordinates, applies a
       penalty stop torque between link i-1 and link i with the stiffness
       and damping of <custom> link_stop_stiffness / link_stop_damping. -->
  <tendon>
    <fixed name="q1" limited="true" range="-2.9 2.9"><joint joint="motor1" coef="1"/><joint joint="spring1" coef="1"/></fixed>
    <fixed name="q2" limited="true" range="-1.7 1.7"><joint joint="motor2" coef="1"/><joint joint="spring2" coef="1"/></fixed>
    <fixed name="q3" limited="true" range="-2.4 2.4"><joint joint="motor3" coef="1"/><joint joint="spring3" coef="1"/></fixed>
    <fixed name="q4" limited="true" range="-1.9 1.9"><joint joint="motor4" coef="1"/><joint joint="spring4" coef="1"/></fixed>
  </tendon>

  <actuator>
    <motor name="tau1" joint="motor1" ctrlrange="-20 20"/>
    <motor name="tau2" joint="motor2" ctrlrange="-20 20"/>
    <motor name="tau3" joint="motor3" ctrlrange="-10 10"/>
    <motor name="tau4" joint="motor4" ctrlrange="-5 5"/>
  </actuator>

  <custom>
    <!-- penalty link stops in biorob-sim (N m/rad, N m s/rad) -->
    <numeric name="link_stop_stiffness" data="2000"/>
    <numeric name="link_stop_damping" data="20"/>
    <numeric name="ctrl_rate_hz" data="1000"/>
    <numeric name="sensor_rate_hz" data="480"/>
    <numeric name="kp_motor" data="150 150 80 40"/>
    <numeric name="kd_motor" data="2.0 2.0 1.5 1.0"/>
    <numeric name="kp_link" data="30 30 15 5"/>
    <numeric name="kd_link" data="8 8 5 3"/>
    <numeric name="est_spring_stiffness" data="59 61 29.5 10.2"/>
    <numeric name="est_stiction" data="0.18 0.18 0.18 0.18"/>
    <numeric name="stiction_deadband" data="0.01"/>
    <text name="est_body_names" data="link1 link2 link3 link4 putter_shaft putter_head"/>
    <numeric name="est_body_mass" data="0.60 0.51 0.34 0.255 0.05 0.245"/>
    <numeric name="q_min" data="-2.9 -1.7 -2.4 -1.9"/>
    <numeric name="q_max" data="2.9 1.7 2.4 1.9"/>
    <!-- the putting task (docs/arm.md §5): a regulation ball (kg, m), the
         putter-ball coefficient of restitution, the ball-green sliding
         friction, the hole's diameter (m) and the centred capture speed (m/s) -->
    <numeric name="ball_mass" data="0.04593"/>
    <numeric name="ball_radius" data="0.02134"/>
    <numeric name="ball_putter_restitution" data="0.8"/>
    <numeric name="ball_green_friction" data="0.3"/>
    <numeric name="hole_diameter" data="0.108"/>
    <numeric name="hole_capture_speed" data="1.31"/>
  </custom>
</mujoco>
