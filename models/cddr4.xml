<mujoco model="cddr4">
  <!-- Planar 4-cable direct-driven robot. Units: m, kg, s, N.
       Anchor positions: Table 2 of shared/paper.md. -->
  <compiler angle="radian" autolimits="true"/>

  <!-- the physics plant's default: RK4 at 0.5 ms, half the servo time constant m/kv (1 ms); the
       record grid is 1 ms (python -m cddr_mj.bench convergence) -->
  <option timestep="0.0005" integrator="RK4"/>

  <default>
    <default class="cddr4">
      <geom contype="0" conaffinity="0"/>
      <site group="3"/>
      <default class="anchor">
        <site type="sphere" size="0.012" rgba="0.75 0.15 0.15 1" group="2"/>
      </default>
      <default class="frame">
        <geom type="capsule" size="0.004" rgba="0.45 0.45 0.5 1" group="2"/>
      </default>
      <default class="slide">
        <joint type="slide" damping="0" armature="0"/>
      </default>
      <default class="effector">
        <geom type="sphere" size="0.015" rgba="0.1 0.35 0.8 1" group="1"/>
      </default>
      <default class="cable">
        <tendon width="0.003" rgba="0.9 0.55 0.1 1"/>
      </default>
      <!-- kv: N per (m/s) of cable-rate error; forcerange: a cable only pulls, 50 N at most -->
      <default class="winch">
        <velocity kv="100" forcerange="-50 0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <site name="anchor_1" class="anchor" pos="-0.35 -0.35 0"/>
    <site name="anchor_2" class="anchor" pos="0.35 -0.35 0"/>
    <site name="anchor_3" class="anchor" pos="0.35 0.35 0"/>
    <site name="anchor_4" class="anchor" pos="-0.35 0.35 0"/>

    <geom name="frame_1" class="frame" fromto="-0.35 -0.35 0 0.35 -0.35 0"/>
    <geom name="frame_2" class="frame" fromto="0.35 -0.35 0 0.35 0.35 0"/>
    <geom name="frame_3" class="frame" fromto="0.35 0.35 0 -0.35 0.35 0"/>
    <geom name="frame_4" class="frame" fromto="-0.35 0.35 0 -0.35 -0.35 0"/>

    <body name="effector" childclass="cddr4">
      <joint name="x" class="slide" axis="1 0 0"/>
      <joint name="y" class="slide" axis="0 1 0"/>
      <!-- point mass: 0.1 kg -->
      <geom name="effector" class="effector" mass="0.1"/>
      <site name="attach" size="0.004"/>
    </body>
  </worldbody>

  <tendon>
    <spatial name="cable_1" class="cable">
      <site site="anchor_1"/>
      <site site="attach"/>
    </spatial>
    <spatial name="cable_2" class="cable">
      <site site="anchor_2"/>
      <site site="attach"/>
    </spatial>
    <spatial name="cable_3" class="cable">
      <site site="anchor_3"/>
      <site site="attach"/>
    </spatial>
    <spatial name="cable_4" class="cable">
      <site site="anchor_4"/>
      <site site="attach"/>
    </spatial>
  </tendon>

  <!-- ctrl: commanded cable-length rate, m/s; force: N (negative pulls) -->
  <actuator>
    <velocity name="winch_1" class="winch" tendon="cable_1"/>
    <velocity name="winch_2" class="winch" tendon="cable_2"/>
    <velocity name="winch_3" class="winch" tendon="cable_3"/>
    <velocity name="winch_4" class="winch" tendon="cable_4"/>
  </actuator>

  <!-- position m, lengths m, rates m/s, winch forces N (tension = -force) -->
  <sensor>
    <jointpos name="pos_x" joint="x"/>
    <jointpos name="pos_y" joint="y"/>
    <tendonpos name="length_1" tendon="cable_1"/>
    <tendonpos name="length_2" tendon="cable_2"/>
    <tendonpos name="length_3" tendon="cable_3"/>
    <tendonpos name="length_4" tendon="cable_4"/>
    <tendonvel name="rate_1" tendon="cable_1"/>
    <tendonvel name="rate_2" tendon="cable_2"/>
    <tendonvel name="rate_3" tendon="cable_3"/>
    <tendonvel name="rate_4" tendon="cable_4"/>
    <actuatorfrc name="force_1" actuator="winch_1"/>
    <actuatorfrc name="force_2" actuator="winch_2"/>
    <actuatorfrc name="force_3" actuator="winch_3"/>
    <actuatorfrc name="force_4" actuator="winch_4"/>
  </sensor>
</mujoco>
