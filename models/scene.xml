<mujoco model="cddr4 scene">
  <include file="cddr4.xml"/>

  <statistic center="0 0 0" extent="0.5"/>

  <visual>
    <!-- CPU rendering: no multisampling; shadows are switched off at render time -->
    <quality offsamples="0" shadowsize="0"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <global offwidth="1920" offheight="1080"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.93 0.93 0.93" rgb2="0.87 0.87 0.87"
      width="300" height="300" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 2" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" pos="0 0 -0.03" material="grid"
      contype="0" conaffinity="0"/>
    <!-- top-down view of the whole frame -->
    <camera name="top" pos="0 0 1.9" xyaxes="1 0 0 0 1 0" fovy="25"/>
  </worldbody>
</mujoco>
