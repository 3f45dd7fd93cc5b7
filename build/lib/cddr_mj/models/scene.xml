<mujoco model="cddr4 scene">
  <include file="cddr4.xml"/>

  <statistic center="0 0 0" extent="0.5"/>

  <visual>
    <!-- CPU rendering: no multisampling; shadows are switched off at render time -->
    <quality offsamples="0" shadowsize="0" numslices="16" numstacks="8"/>
    <headlight diffuse="0.4 0.4 0.4" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <material name="floor" rgba="0.94 0.94 0.92 1" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 2" dir="0 0 -1" directional="true" castshadow="false" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
    <geom name="floor" type="plane" size="1.2 1.2 0.4" pos="0 0 -0.03" material="floor"
      contype="0" conaffinity="0"/>
    <!-- top-down view of the whole frame -->
    <camera name="top" pos="0 0.06 1.9" xyaxes="1 0 0 0 1 0" fovy="30"/>
  </worldbody>
</mujoco>
