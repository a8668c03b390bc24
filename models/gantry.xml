<!--
  Dual-drive (H-type) gantry stage: the ground-truth machine of gantry-twin.

  Structure follows the lumped-parameter model of Fig. 2 in
  "Model-based decoupling control method for dual-drive gantry stages";
  every physical value is Table I's and is overwritten by the parameter set
  that gantry_twin.twin.build applies (models/table1.toml holds the same values).
  Conventions (docs/conventions.md): world x along the X rails,
  world y along the cross-arm, yaw positive counter-clockwise about +z;
  carriage 1 on the rail at y = -L_b/2, carriage 2 at y = +L_b/2, payload
  centre of mass at (-d, Y) in the cross-arm frame.

  The closed chain carriage1 - crossarm - flexure2 - carriage2 is cut at
  flexure 2 and closed by the weld "loop_closure". The flexure plate of
  joint 2 also slides along y ("transverse2") to absorb the L_b (1 - cos Θ)
  change of length. Only the z inertias act: the stage is planar.
-->
<mujoco model="gantry">
  <compiler angle="radian" autolimits="true"/>

  <!-- RK4 integrates piecewise-constant (zero-order-hold) forces exactly to
       O(dt^5); semi-implicit Euler would shift positions by v*dt/2, i.e.
       100 um at 2 m/s with dt = 0.1 ms.
       island="disable": the gantry is one kinematic tree closed on itself, a single
       constraint island, so building islands buys nothing and costs about 3 us of a
       25 us step; every result is bit-identical without it.
       Kept on, measured: warm start (off saves 1 us a step and moves positions by
       1e-16 m, but with quantised encoders such a change flips a count now and then
       and a realism run departs by up to 0.1 um; MuJoCo's soft frictionloss needs it
       to hold stiction). The same holds for closing the loop by a connect and a yaw
       joint equality instead of the weld (4 rows against 6, 1.5 us a step). -->
  <option timestep="1e-4" integrator="RK4" solver="Newton" iterations="50"
          tolerance="1e-12" ls_iterations="20">
    <flag contact="disable" autoreset="disable" diagexact="enable" island="disable"/>
  </option>
  <!-- userdata[0] holds the address of the twin's native control context: MuJoCo hands
       its control callback nothing but the model and the data (twin/native_control.py). -->
  <size nuserdata="1"/>

  <default>
    <default class="gantry">
      <!-- Geoms are visual only: masses come from the inertial elements. -->
      <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
      <!-- frictionloss states c_c for MuJoCo's own (soft) Coulomb friction, used
           when this file is simulated on its own. The twin takes the values
           over and replaces that soft law with the paper's exact stick-slip law
           (twin/friction.py): the stick equalities below hold a stuck joint. -->
      <joint solreffriction="2e-4 1" solimpfriction="0.9999 0.9999 0.001"/>
      <!-- 0.2 ms is the shortest time constant refsafe allows at a 0.1 ms step;
           0.9999 is MuJoCo's cap on the impedance (a larger value acts as 0.9999). -->
      <equality solref="2e-4 1" solimp="0.9999 0.9999 0.001"/>
      <default class="rail_slide">
        <!-- Mechanical end stops just beyond the +-0.2 m stroke. -->
        <joint type="slide" axis="1 0 0" range="-0.225 0.225"/>
      </default>
      <default class="flexure">
        <!-- Yaw mechanically limited to about +-0.1 rad (X1 - X2 = +-60 mm). -->
        <joint type="hinge" axis="0 0 1" range="-0.1 0.1"/>
      </default>
      <default class="motor">
        <motor gear="1"/>
      </default>
      <default class="structure">
        <geom rgba="0.45 0.47 0.5 1"/>
      </default>
      <default class="moving">
        <geom rgba="0.85 0.55 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The base carries the rails and the magnet tracks. Fixed here (the exact
         model); the realism "base" mode (twin/build.py) moves both carriages
         into it and gives it a slide joint "base_x" on a spring, so that the
         encoders, which measure carriage against rail, read relative to it. -->
    <body name="base" childclass="gantry">
      <geom name="rail1" class="structure" pos="0 -0.3625 -0.03" size="0.35 0.02 0.02"/>
      <geom name="rail2" class="structure" pos="0 0.3625 -0.03" size="0.35 0.02 0.02"/>
    </body>

    <body name="carriage1" childclass="gantry" pos="0 -0.3625 0">
      <!-- m_1 = 10.2 kg, Table I: mass of actuator X1. -->
      <inertial pos="0 0 0" mass="10.2" diaginertia="0.02 0.02 0.02"/>
      <!-- c_g1 = 14.5 N/(m/s), c_c1 = 16.8 N, Table I. -->
      <joint name="x1" class="rail_slide" damping="14.5" frictionloss="16.8"/>
      <geom name="carriage1" class="moving" size="0.06 0.04 0.02"/>

      <body name="crossarm" pos="0 0.3625 0.04">
        <!-- m_b = 22.8 kg; J_b = 1.0 kg m^2 (Table I) less the 5 % that
             flexure2 carries: it yaws with the cross-arm. -->
        <inertial pos="0 0 0" mass="22.8" diaginertia="0.95 0.95 0.95"/>
        <!-- k_b1 = 1987.5 Nm/rad, c_b1 = 9 Nm/(rad/s), Table I. -->
        <joint name="flex1" class="flexure" pos="0 -0.3625 0" stiffness="1987.5"
               damping="9"/>
        <geom name="crossarm" class="moving" size="0.03 0.3625 0.02"/>

        <body name="payload" pos="0 0 0.04">
          <!-- m_h = 10.1 kg, J_h = 0.05 kg m^2, centre of mass at x = -d with
               d = 0.1 m, Table I. -->
          <inertial pos="-0.1 0 0" mass="10.1" diaginertia="0.05 0.05 0.05"/>
          <!-- c_y = 10 N/(m/s), c_cy = 11.6 N, Table I. -->
          <joint name="y" type="slide" axis="0 1 0" range="-0.225 0.225"
                 damping="10" frictionloss="11.6"/>
          <geom name="payload" class="moving" pos="-0.1 0 0" size="0.08 0.125 0.02"/>
        </body>
      </body>
    </body>

    <body name="carriage2" childclass="gantry" pos="0 0.3625 0">
      <!-- m_2 = 10.7 kg, Table I, less the 5 % carried by flexure2. -->
      <inertial pos="0 0 0" mass="10.165" diaginertia="0.02 0.02 0.02"/>
      <!-- c_g2 = 20.3 N/(m/s), c_c2 = 18.35 N, Table I. -->
      <joint name="x2" class="rail_slide" damping="20.3" frictionloss="18.35"/>
      <geom name="carriage2" class="moving" size="0.06 0.04 0.02"/>

      <body name="flexure2" pos="0 0 0.04">
        <!-- Flexure plate and clamp of joint 2: 5 % of m_2 = 0.535 kg and 5 %
             of J_b = 0.05 kg m^2 of yaw inertia, both taken out of m_2 and J_b
             so the totals stay Table I's. A physical mass and inertia keep the
             loop closure stiff (a soft equality with a near-massless body). -->
        <inertial pos="0 0 0" mass="0.535" diaginertia="0.05 0.05 0.05"/>
        <joint name="transverse2" type="slide" axis="0 1 0"/>
        <!-- k_b2 = 1987.5 Nm/rad, c_b2 = 9 Nm/(rad/s), Table I. -->
        <joint name="flex2" class="flexure" stiffness="1987.5" damping="9"/>
        <geom name="flexure2" class="structure" size="0.01 0.02 0.02"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <weld name="loop_closure" class="gantry" body1="crossarm" body2="flexure2"/>
    <!-- Static friction: inactive until the joint sticks; the twin then sets
         polycoef[0] to the position where it stopped (twin/friction.py). -->
    <joint name="stick_x1" class="gantry" joint1="x1" polycoef="0 0 0 0 0" active="false"/>
    <joint name="stick_x2" class="gantry" joint1="x2" polycoef="0 0 0 0 0" active="false"/>
    <joint name="stick_y" class="gantry" joint1="y" polycoef="0 0 0 0 0" active="false"/>
  </equality>

  <actuator>
    <!-- Peak forces are drive ratings, not Table I values: about twice the
         force of a 20 m/s^2 move of the whole stage on one motor. -->
    <motor name="F1" class="motor" joint="x1" ctrlrange="-1500 1500" forcerange="-1500 1500"/>
    <motor name="F2" class="motor" joint="x2" ctrlrange="-1500 1500" forcerange="-1500 1500"/>
    <motor name="Fy" class="motor" joint="y" ctrlrange="-800 800" forcerange="-800 800"/>
  </actuator>

  <sensor>
    <jointpos name="x1_pos" joint="x1"/>
    <jointpos name="x2_pos" joint="x2"/>
    <jointpos name="y_pos" joint="y"/>
    <jointvel name="x1_vel" joint="x1"/>
    <jointvel name="x2_vel" joint="x2"/>
    <jointvel name="y_vel" joint="y"/>
    <actuatorfrc name="F1_force" actuator="F1"/>
    <actuatorfrc name="F2_force" actuator="F2"/>
    <actuatorfrc name="Fy_force" actuator="Fy"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
