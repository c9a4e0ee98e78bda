<!-- The flexible-joint arm puma560_textbook for MuJoCo: written by flexjoint_gen 0.1.0 from puma560_textbook.toml. -->
<mujoco model="puma560_textbook">
  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.0001">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>
  <worldbody>
    <body name="joint1_link" pos="0 0 0.67183" quat="1.0 0 0 0">
      <joint name="joint1" type="hinge" axis="0 0 1.0" damping="0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="0" fullinertia="0 1.3122898098291254e-33 0.35 0 0 2.143131898507868e-17"/>
      <geom type="sphere" size="0.03122470339272285" mass="0"/>
      <body name="joint2_link" pos="0 0 0" quat="0.7071067811865476 0.7071067811865475 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1.0" damping="0" armature="0" limited="false"/>
        <inertial pos="0.068 0.006 0.2275" mass="17.4" fullinertia="0.13 0.524 0.539 0 0 0"/>
        <geom type="capsule" fromto="0 0 0 0.4318 0 0.15005" size="0.03122470339272285" mass="0"/>
        <body name="joint3_link" pos="0.4318 0 0.15005" quat="1.0 0 0 0">
          <joint name="joint3" type="hinge" axis="0 0 1.0" damping="0" armature="0" limited="false"/>
          <inertial pos="0 0.07 0.014100000000000003" mass="4.8" fullinertia="0.066 0.0125 0.086 0 0 -4.500576986866523e-18"/>
          <geom type="capsule" fromto="0 0 0 0.0203 0.4318 2.6440124393591356e-17" size="0.03122470339272285" mass="0"/>
          <body name="joint4_link" pos="0.0203 0.4318 2.6440124393591356e-17" quat="0.7071067811865476 -0.7071067811865475 0 0">
            <joint name="joint4" type="hinge" axis="0 0 1.0" damping="0" armature="0" limited="false"/>
            <inertial pos="0 1.1634144591899855e-18 0.019" mass="0.82" fullinertia="0.0018 0.0018 0.0013 0 0 -3.0616169978683835e-20"/>
            <geom type="sphere" size="0.03122470339272285" mass="0"/>
            <body name="joint5_link" pos="0 0 0" quat="0.7071067811865476 0.7071067811865475 0 0">
              <joint name="joint5" type="hinge" axis="0 0 1.0" damping="0" armature="0" limited="false"/>
              <inertial pos="0 0 0" mass="0.34" fullinertia="0.0003 0.0003 0.0004 0 0 -6.1232339957367686e-21"/>
              <geom type="sphere" size="0.03122470339272285" mass="0"/>
              <body name="joint6_link" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865475 0 0">
                <joint name="joint6" type="hinge" axis="0 0 1.0" damping="0" armature="0" limited="false"/>
                <inertial pos="0 0 0.032" mass="0.09" fullinertia="0.00015 0.00015 4e-05 0 0 0"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.032" size="0.03122470339272285" mass="0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="joint1_rotor">
      <joint name="joint1_motor" type="hinge" axis="0 0 1" damping="5.8018" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.78403 0.78403 0.78403"/>
    </body>
    <body name="joint2_rotor">
      <joint name="joint2_motor" type="hinge" axis="0 0 1" damping="9.4969" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="2.32481 2.32481 2.32481"/>
    </body>
    <body name="joint3_rotor">
      <joint name="joint3_motor" type="hinge" axis="0 0 1" damping="3.9804" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.576873 0.576873 0.576873"/>
    </body>
    <body name="joint4_rotor">
      <joint name="joint4_motor" type="hinge" axis="0 0 1" damping="0.41165" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.190791 0.190791 0.190791"/>
    </body>
    <body name="joint5_rotor">
      <joint name="joint5_motor" type="hinge" axis="0 0 1" damping="0.42728" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.170706 0.170706 0.170706"/>
    </body>
    <body name="joint6_rotor">
      <joint name="joint6_motor" type="hinge" axis="0 0 1" damping="0.21582" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.194065 0.194065 0.194065"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="joint1_spring" stiffness="10000.0" springlength="0 0" limited="false">
      <joint joint="joint1_motor" coef="1"/>
      <joint joint="joint1" coef="-1"/>
    </fixed>
    <fixed name="joint2_spring" stiffness="10000.0" springlength="0 0" limited="false">
      <joint joint="joint2_motor" coef="1"/>
      <joint joint="joint2" coef="-1"/>
    </fixed>
    <fixed name="joint3_spring" stiffness="10000.0" springlength="0 0" limited="false">
      <joint joint="joint3_motor" coef="1"/>
      <joint joint="joint3" coef="-1"/>
    </fixed>
    <fixed name="joint4_spring" stiffness="2000.0" springlength="0 0" limited="false">
      <joint joint="joint4_motor" coef="1"/>
      <joint joint="joint4" coef="-1"/>
    </fixed>
    <fixed name="joint5_spring" stiffness="2000.0" springlength="0 0" limited="false">
      <joint joint="joint5_motor" coef="1"/>
      <joint joint="joint5" coef="-1"/>
    </fixed>
    <fixed name="joint6_spring" stiffness="2000.0" springlength="0 0" limited="false">
      <joint joint="joint6_motor" coef="1"/>
      <joint joint="joint6" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="joint1_motor" joint="joint1_motor" gear="1" ctrllimited="false" forcelimited="false"/>
    <motor name="joint2_motor" joint="joint2_motor" gear="1" ctrllimited="false" forcelimited="false"/>
    <motor name="joint3_motor" joint="joint3_motor" gear="1" ctrllimited="false" forcelimited="false"/>
    <motor name="joint4_motor" joint="joint4_motor" gear="1" ctrllimited="false" forcelimited="false"/>
    <motor name="joint5_motor" joint="joint5_motor" gear="1" ctrllimited="false" forcelimited="false"/>
    <motor name="joint6_motor" joint="joint6_motor" gear="1" ctrllimited="false" forcelimited="false"/>
  </actuator>
</mujoco>
