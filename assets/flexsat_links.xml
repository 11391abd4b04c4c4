<mujoco model="flexsat_links">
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
      <inertial pos="0.0625 0 0" mass="2.5" diaginertia="240.002 240.002 400.003"/>
      <joint name="hub"/>
      <geom name="hub" size="0.25 0.05" type="cylinder" contype="0" conaffinity="0" material="decoration"/>
      <geom name="hub_axis" size="0.01 2.5" pos="2.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="1 1 1 0.7" mass="0"/>
      <site name="root"/>
      <body name="link_1" pos="0.125 0 0">
        <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
        <joint name="hinge_1" stiffness="480"/>
        <geom name="link_1" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
        <body name="link_2" pos="0.25 0 0">
          <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
          <joint name="hinge_2" stiffness="480"/>
          <geom name="link_2" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
          <body name="link_3" pos="0.25 0 0">
            <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
            <joint name="hinge_3" stiffness="480"/>
            <geom name="link_3" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
            <body name="link_4" pos="0.25 0 0">
              <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
              <joint name="hinge_4" stiffness="480"/>
              <geom name="link_4" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
              <body name="link_5" pos="0.25 0 0">
                <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                <joint name="hinge_5" stiffness="480"/>
                <geom name="link_5" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                <body name="link_6" pos="0.25 0 0">
                  <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                  <joint name="hinge_6" stiffness="480"/>
                  <geom name="link_6" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                  <body name="link_7" pos="0.25 0 0">
                    <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                    <joint name="hinge_7" stiffness="480"/>
                    <geom name="link_7" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                    <body name="link_8" pos="0.25 0 0">
                      <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                      <joint name="hinge_8" stiffness="480"/>
                      <geom name="link_8" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                      <body name="link_9" pos="0.25 0 0">
                        <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                        <joint name="hinge_9" stiffness="480"/>
                        <geom name="link_9" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                        <body name="link_10" pos="0.25 0 0">
                          <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                          <joint name="hinge_10" stiffness="480"/>
                          <geom name="link_10" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                          <body name="link_11" pos="0.25 0 0">
                            <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                            <joint name="hinge_11" stiffness="480"/>
                            <geom name="link_11" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                            <body name="link_12" pos="0.25 0 0">
                              <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                              <joint name="hinge_12" stiffness="480"/>
                              <geom name="link_12" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                              <body name="link_13" pos="0.25 0 0">
                                <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                <joint name="hinge_13" stiffness="480"/>
                                <geom name="link_13" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                <body name="link_14" pos="0.25 0 0">
                                  <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                  <joint name="hinge_14" stiffness="480"/>
                                  <geom name="link_14" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                  <body name="link_15" pos="0.25 0 0">
                                    <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                    <joint name="hinge_15" stiffness="480"/>
                                    <geom name="link_15" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                    <body name="link_16" pos="0.25 0 0">
                                      <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                      <joint name="hinge_16" stiffness="480"/>
                                      <geom name="link_16" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                      <body name="link_17" pos="0.25 0 0">
                                        <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                        <joint name="hinge_17" stiffness="480"/>
                                        <geom name="link_17" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                        <body name="link_18" pos="0.25 0 0">
                                          <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                          <joint name="hinge_18" stiffness="480"/>
                                          <geom name="link_18" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                          <body name="link_19" pos="0.25 0 0">
                                            <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                            <joint name="hinge_19" stiffness="480"/>
                                            <geom name="link_19" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                            <body name="link_20" pos="0.25 0 0">
                                              <inertial pos="0.0625 0 0" mass="2.5" diaginertia="3.25521e-06 0.00325521 0.00325521"/>
                                              <joint name="hinge_20" stiffness="480"/>
                                              <geom name="link_20" size="0.03 0.0625" pos="0.0625 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" material="self"/>
                                              <site name="tip" pos="0.125 0 0"/>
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
    </body>
    <body name="reference" mocap="true">
      <geom name="reference" size="0.015 2.875" pos="2.875 0 -0.06" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.3 0.85 0.35 0.8" mass="0"/>
      <geom name="reference_tip" size="0.07" pos="5 0 -0.06" contype="0" conaffinity="0" rgba="0.3 0.85 0.35 0.5" mass="0"/>
    </body>
  </worldbody>

  <actuator>
    <general name="hub_torque" joint="hub" ctrllimited="false"/>
  </actuator>

  <sensor>
    <jointpos joint="hub" name="hub_angle"/>
    <jointvel joint="hub" name="hub_rate"/>
    <framepos objtype="site" objname="tip" name="tip_pos"/>
  </sensor>
</mujoco>
