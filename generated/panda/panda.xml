<!-- The flexible-joint arm panda for MuJoCo: written by flexjoint_gen 0.1.0 from panda.toml. -->
<!-- Coulomb friction of panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7 not written (MuJoCo's frictionloss is another model; docs/mujoco.md) -->
<mujoco model="panda">
  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.001">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>
  <worldbody>
    <body name="panda_joint1_link" pos="0 0 0.333" quat="1.0 0 0 0">
      <joint name="panda_joint1" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
      <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
      <geom type="sphere" size="0.02424524665430692" mass="0"/>
      <body name="panda_joint2_link" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865475 0 0">
        <joint name="panda_joint2" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
        <inertial pos="-0.003141 -0.028719999999999996 0.0034949999999999994" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
        <geom type="capsule" fromto="0 0 0 0 -0.316 0" size="0.02424524665430692" mass="0"/>
        <body name="panda_joint3_link" pos="0 -0.316 0" quat="0.7071067811865476 0.7071067811865475 0 0">
          <joint name="panda_joint3" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
          <inertial pos="0.027518 0.03925200000000001 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
          <geom type="capsule" fromto="0 0 0 0.0825 0 0" size="0.02424524665430692" mass="0"/>
          <body name="panda_joint4_link" pos="0.0825 0 0" quat="0.7071067811865476 0.7071067811865475 0 0">
            <joint name="panda_joint4" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
            <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
            <geom type="capsule" fromto="0 0 0 -0.0825 0.384 0" size="0.02424524665430692" mass="0"/>
            <body name="panda_joint5_link" pos="-0.0825 0.384 0" quat="0.7071067811865476 -0.7071067811865475 0 0">
              <joint name="panda_joint5" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
              <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
              <geom type="sphere" size="0.02424524665430692" mass="0"/>
              <body name="panda_joint6_link" pos="0 0 0" quat="0.7071067811865476 0.7071067811865475 0 0">
                <joint name="panda_joint6" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
                <inertial pos="0.060149 -0.014117 -0.010517000000000002" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                <geom type="capsule" fromto="0 0 0 0.088 0 0" size="0.02424524665430692" mass="0"/>
                <body name="panda_joint7_link" pos="0.088 0 0" quat="0.7071067811865476 0.7071067811865475 0 0">
                  <joint name="panda_joint7" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
                  <inertial pos="0.0017208742976286557 0.0013603544171612299 0.1004852811486558" mass="1.4955219999999998" fullinertia="0.01652985371263463 0.014107248642161837 0.006676955556640956 0.0003948922971191777 -0.0007066957106145017 -0.0010511053270467077"/>
                  <geom type="capsule" fromto="0 0 0 0.0017208742976286557 0.0013603544171612299 0.1004852811486558" size="0.02424524665430692" mass="0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="panda_joint1_rotor">
      <joint name="panda_joint1_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.2 0.2 0.2"/>
    </body>
    <body name="panda_joint2_rotor">
      <joint name="panda_joint2_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.2 0.2 0.2"/>
    </body>
    <body name="panda_joint3_rotor">
      <joint name="panda_joint3_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.2 0.2 0.2"/>
    </body>
    <body name="panda_joint4_rotor">
      <joint name="panda_joint4_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.2 0.2 0.2"/>
    </body>
    <body name="panda_joint5_rotor">
      <joint name="panda_joint5_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
    </body>
    <body name="panda_joint6_rotor">
      <joint name="panda_joint6_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
    </body>
    <body name="panda_joint7_rotor">
      <joint name="panda_joint7_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="panda_joint1_spring" stiffness="7000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint1_motor" coef="1"/>
      <joint joint="panda_joint1" coef="-1"/>
    </fixed>
    <fixed name="panda_joint2_spring" stiffness="7000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint2_motor" coef="1"/>
      <joint joint="panda_joint2" coef="-1"/>
    </fixed>
    <fixed name="panda_joint3_spring" stiffness="7000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint3_motor" coef="1"/>
      <joint joint="panda_joint3" coef="-1"/>
    </fixed>
    <fixed name="panda_joint4_spring" stiffness="7000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint4_motor" coef="1"/>
      <joint joint="panda_joint4" coef="-1"/>
    </fixed>
    <fixed name="panda_joint5_spring" stiffness="3000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint5_motor" coef="1"/>
      <joint joint="panda_joint5" coef="-1"/>
    </fixed>
    <fixed name="panda_joint6_spring" stiffness="3000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint6_motor" coef="1"/>
      <joint joint="panda_joint6" coef="-1"/>
    </fixed>
    <fixed name="panda_joint7_spring" stiffness="3000.0" springlength="0 0" limited="false">
      <joint joint="panda_joint7_motor" coef="1"/>
      <joint joint="panda_joint7" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="panda_joint1_motor" joint="panda_joint1_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-87.0 87.0"/>
    <motor name="panda_joint2_motor" joint="panda_joint2_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-87.0 87.0"/>
    <motor name="panda_joint3_motor" joint="panda_joint3_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-87.0 87.0"/>
    <motor name="panda_joint4_motor" joint="panda_joint4_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-87.0 87.0"/>
    <motor name="panda_joint5_motor" joint="panda_joint5_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-12.0 12.0"/>
    <motor name="panda_joint6_motor" joint="panda_joint6_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-12.0 12.0"/>
    <motor name="panda_joint7_motor" joint="panda_joint7_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-12.0 12.0"/>
  </actuator>
</mujoco>
