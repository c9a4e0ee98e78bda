<!-- The flexible-joint arm planar_2r for MuJoCo: written by flexjoint_gen 0.1.0 from planar_2r.toml. -->
<mujoco model="planar_2r">
  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>
  <option gravity="0 -9.81 0" integrator="RK4" timestep="0.01">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>
  <worldbody>
    <body name="joint1_link" pos="0 0 0" quat="1.0 0 0 0">
      <joint name="joint1" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
      <inertial pos="0.25 0 0" mass="2.0" fullinertia="4.1666666666666665e-05 0.041666666666666664 0.041666666666666664 0 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.01" mass="0"/>
      <body name="joint2_link" pos="0.5 0 0" quat="1.0 0 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
        <inertial pos="0.2 0 0" mass="1.5" fullinertia="2e-05 0.02 0.02 0 0 0"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.01" mass="0"/>
      </body>
    </body>
    <body name="joint1_rotor">
      <joint name="joint1_motor" type="hinge" axis="0 0 1" damping="0.05" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
    </body>
    <body name="joint2_rotor">
      <joint name="joint2_motor" type="hinge" axis="0 0 1" damping="0.05" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.04 0.04 0.04"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="joint1_spring" stiffness="100.0" springlength="0 0" limited="false">
      <joint joint="joint1_motor" coef="1"/>
      <joint joint="joint1" coef="-1"/>
    </fixed>
    <fixed name="joint2_spring" stiffness="80.0" springlength="0 0" limited="false">
      <joint joint="joint2_motor" coef="1"/>
      <joint joint="joint2" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="joint1_motor" joint="joint1_motor" gear="1" ctrllimited="false" forcelimited="false"/>
    <motor name="joint2_motor" joint="joint2_motor" gear="1" ctrllimited="false" forcelimited="false"/>
  </actuator>
</mujoco>
