<mujoco model="flexsat_flexcomp">
  <compiler angle="radian"/>

  <option timestep="0.005" gravity="0 0 0">
    <flag contact="disable" autoreset="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.8 0.8 0.8" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture type="skybox" colorspace="auto" name="skybox" builtin="gradient" mark="random" rgb1="0.4 0.6 0.8" rgb2="0 0 0" markrgb="1 1 1" width="800" height="4800"/>
    <texture type="2d" colorspace="auto" name="grid" builtin="checker" mark="edge" rgb1="0.1 0.2 0.3" rgb2="0.2 0.3 0.4" markrgb="0.2 0.3 0.4" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" reflectance="0.2"/>
    <material name="self" rgba="0.7 0.5 0.3 1"/>
    <material name="decoration" rgba="0.3 0.5 0.7 1"/>
  </asset>

  <worldbody>
    <geom name="floor" size="20 20 0.1" pos="0 0 -0.25" type="plane" contype="0" conaffinity="0" material="grid"/>
    <camera name="top" pos="2.5 0 5.5"/>
    <camera name="oblique" quat="0.894427 0.447214 0 0" pos="2.5 -4.5 3.375"/>
    <light name="sun" pos="2.5 0 15"/>
    <body name="hub">
      <inertial pos="0 0 0" mass="1e-06" diaginertia="240 240 400"/>
      <joint name="hub"/>
      <geom name="hub" size="0.25 0.05" type="cylinder" contype="0" conaffinity="0" material="decoration"/>
      <geom name="hub_axis" size="0.01 2.5" pos="2.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="1 1 1 0.7" mass="0"/>
      <site name="root"/>
      <body name="beam_2" pos="0.25 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_3" pos="0.5 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_4" pos="0.75 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_5" pos="1 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_6" pos="1.25 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_7" pos="1.5 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_8" pos="1.75 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_9" pos="2 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_10" pos="2.25 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_11" pos="2.5 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_12" pos="2.75 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_13" pos="3 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_14" pos="3.25 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_15" pos="3.5 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_16" pos="3.75 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_17" pos="4 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_18" pos="4.25 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_19" pos="4.5 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_20" pos="4.75 0 0">
        <inertial pos="0 0 0" mass="5" diaginertia="5e-06 5e-06 5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
      </body>
      <body name="beam_21" pos="5 0 0">
        <inertial pos="0 0 0" mass="2.5" diaginertia="2.5e-06 2.5e-06 2.5e-06"/>
        <joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/>
        <site name="tip"/>
      </body>
    </body>
    <body name="reference" mocap="true">
      <geom name="reference" size="0.015 2.875" pos="2.875 0 -0.06" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.3 0.85 0.35 0.8" mass="0"/>
      <geom name="reference_tip" size="0.07" pos="5 0 -0.06" contype="0" conaffinity="0" rgba="0.3 0.85 0.35 0.5" mass="0"/>
    </body>
  </worldbody>

  <deformable>
    <flex name="beam" dim="1" radius="0.02" material="self" body="hub hub beam_2 beam_3 beam_4 beam_5 beam_6 beam_7 beam_8 beam_9 beam_10 beam_11 beam_12 beam_13 beam_14 beam_15 beam_16 beam_17 beam_18 beam_19 beam_20 beam_21" vertex="-0.00025 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0" element="0 1 1 2 2 3 3 4 4 5 5 6 6 7 7 8 8 9 9 10 10 11 11 12 12 13 13 14 14 15 15 16 16 17 17 18 18 19 19 20 20 21">
      <contact contype="0" conaffinity="0"/>
      <elasticity young="9.5493e+08"/>
    </flex>
  </deformable>

  <equality>
    <flex flex="beam"/>
  </equality>

  <actuator>
    <general name="hub_torque" joint="hub" ctrllimited="false"/>
  </actuator>

  <sensor>
    <jointpos joint="hub" name="hub_angle"/>
    <jointvel joint="hub" name="hub_rate"/>
    <framepos objtype="site" objname="tip" name="tip_pos"/>
  </sensor>
</mujoco>
