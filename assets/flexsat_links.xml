<mujoco model="flexsat_links">
  <compiler angle="radian"/>

  <option timestep="0.005" gravity="0 0 0">
    <flag contact="disable" autoreset="disable"/>
  </option>

  <worldbody>
    <camera name="top" pos="2.5 0 11"/>
    <camera name="oblique" quat="0.894427 0.447214 0 0" pos="2.5 -8 6"/>
    <light name="sun" pos="2.5 0 15"/>
    <body name="hub">
      <inertial pos="0.0625 0 0" mass="2.5" diaginertia="240.002 240.002 400.003"/>
      <joint name="hub"/>
      <geom name="hub" size="0.25 0.05" type="cylinder" contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
      <site name="root"/>
      <body name="link_1" pos="0.125 0 0">
        <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
        <joint name="hinge_1" stiffness="480"/>
        <geom name="link_1" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
        <body name="link_2" pos="0.25 0 0">
          <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
          <joint name="hinge_2" stiffness="480"/>
          <geom name="link_2" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
          <body name="link_3" pos="0.25 0 0">
            <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
            <joint name="hinge_3" stiffness="480"/>
            <geom name="link_3" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
            <body name="link_4" pos="0.25 0 0">
              <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
              <joint name="hinge_4" stiffness="480"/>
              <geom name="link_4" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
              <body name="link_5" pos="0.25 0 0">
                <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                <joint name="hinge_5" stiffness="480"/>
                <geom name="link_5" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                <body name="link_6" pos="0.25 0 0">
                  <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                  <joint name="hinge_6" stiffness="480"/>
                  <geom name="link_6" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                  <body name="link_7" pos="0.25 0 0">
                    <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                    <joint name="hinge_7" stiffness="480"/>
                    <geom name="link_7" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                    <body name="link_8" pos="0.25 0 0">
                      <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                      <joint name="hinge_8" stiffness="480"/>
                      <geom name="link_8" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                      <body name="link_9" pos="0.25 0 0">
                        <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                        <joint name="hinge_9" stiffness="480"/>
                        <geom name="link_9" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                        <body name="link_10" pos="0.25 0 0">
                          <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                          <joint name="hinge_10" stiffness="480"/>
                          <geom name="link_10" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                          <body name="link_11" pos="0.25 0 0">
                            <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                            <joint name="hinge_11" stiffness="480"/>
                            <geom name="link_11" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                            <body name="link_12" pos="0.25 0 0">
                              <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                              <joint name="hinge_12" stiffness="480"/>
                              <geom name="link_12" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                              <body name="link_13" pos="0.25 0 0">
                                <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                <joint name="hinge_13" stiffness="480"/>
                                <geom name="link_13" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                <body name="link_14" pos="0.25 0 0">
                                  <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                  <joint name="hinge_14" stiffness="480"/>
                                  <geom name="link_14" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                  <body name="link_15" pos="0.25 0 0">
                                    <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                    <joint name="hinge_15" stiffness="480"/>
                                    <geom name="link_15" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                    <body name="link_16" pos="0.25 0 0">
                                      <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                      <joint name="hinge_16" stiffness="480"/>
                                      <geom name="link_16" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                      <body name="link_17" pos="0.25 0 0">
                                        <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                        <joint name="hinge_17" stiffness="480"/>
                                        <geom name="link_17" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                        <body name="link_18" pos="0.25 0 0">
                                          <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                          <joint name="hinge_18" stiffness="480"/>
                                          <geom name="link_18" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                          <body name="link_19" pos="0.25 0 0">
                                            <inertial pos="0.125 0 0" mass="5" diaginertia="2.60417e-05 0.0260417 0.0260417"/>
                                            <joint name="hinge_19" stiffness="480"/>
                                            <geom name="link_19" size="0.03 0.125" pos="0.125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
                                            <body name="link_20" pos="0.25 0 0">
                                              <inertial pos="0.0625 0 0" mass="2.5" diaginertia="3.25521e-06 0.00325521 0.00325521"/>
                                              <joint name="hinge_20" stiffness="480"/>
                                              <geom name="link_20" size="0.03 0.0625" pos="0.0625 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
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
