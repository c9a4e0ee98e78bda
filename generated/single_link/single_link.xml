<!-- The flexible-joint arm single_link for MuJoCo: written by flexjoint_gen 0.1.0 from single_link.toml. -->
<mujoco model="single_link">
  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>
  <option gravity="9.8 0 0" integrator="RK4" timestep="0.01">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>
  <worldbody>
    <body name="joint1_link" pos="0 0 0" quat="1.0 0 0 0">
      <joint name="joint1" type="hinge" axis="0 0 1.0" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0.25 0 0" mass="2.5" fullinertia="0.001 0.04375 0.04375 0 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" mass="0"/>
    </body>
    <body name="joint1_rotor">
      <joint name="joint1_motor" type="hinge" axis="0 0 1" damping="0.05" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="joint1_spring" stiffness="15.0" springlength="0 0" limited="false">
      <joint joint="joint1_motor" coef="1"/>
      <joint joint="joint1" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="joint1_motor" joint="joint1_motor" gear="1" ctrllimited="false" forcelimited="false"/>
  </actuator>
</mujoco>
