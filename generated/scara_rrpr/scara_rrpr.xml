<!-- The flexible-joint arm scara_rrpr for MuJoCo: written by flexjoint_gen 0.1.0 from scara_rrpr.toml. -->
<mujoco model="scara_rrpr">
  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.001">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>
  <worldbody>
    <body name="shoulder_link" pos="0 0 0.4" quat="1.0 0 0 0">
      <joint name="shoulder" type="hinge" axis="0 0 1.0" damping="0.2" armature="0" limited="false"/>
      <inertial pos="0.175 0 0" mass="8.0" fullinertia="0.01 0.09 0.09 0 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.022000000000000002" mass="0"/>
      <body name="elbow_link" pos="0.35 0 0" quat="1.0 0 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1.0" damping="0.1" armature="0" limited="false"/>
        <inertial pos="0.15 0 0" mass="5.0" fullinertia="0.005 0.04 0.04 0 0 0"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.022000000000000002" mass="0"/>
        <body name="quill_link" pos="0.3 0 0" quat="6.123233995736766e-17 1.0 0 0">
          <joint name="quill" type="slide" axis="0 0 1.0" damping="5.0" armature="0" limited="false"/>
          <inertial pos="0 0 -0.15" mass="1.5" fullinertia="0.01125 0.01125 0.0001 0 0 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.022000000000000002" mass="0"/>
          <body name="roll_link" pos="0 0 0.05" quat="1.0 0 0 0">
            <joint name="roll" type="hinge" axis="0 0 1.0" damping="0.01" armature="0" limited="false"/>
            <inertial pos="0 0 -0.03" mass="1.0" fullinertia="0.002 0.002 0.002 0 0 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.03" size="0.022000000000000002" mass="0"/>
          </body>
        </body>
      </body>
    </body>
    <body name="shoulder_rotor">
      <joint name="shoulder_motor" type="hinge" axis="0 0 1" damping="0.5" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.5 0.5 0.5"/>
    </body>
    <body name="elbow_rotor">
      <joint name="elbow_motor" type="hinge" axis="0 0 1" damping="0.3" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.2 0.2 0.2"/>
    </body>
    <body name="quill_rotor">
      <joint name="quill_motor" type="slide" axis="0 -1.0 0" damping="20.0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.5 0.5 0.5"/>
    </body>
    <body name="roll_rotor">
      <joint name="roll_motor" type="hinge" axis="0 0 1" damping="0.02" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="shoulder_spring" stiffness="5000.0" springlength="0 0" limited="false">
      <joint joint="shoulder_motor" coef="1"/>
      <joint joint="shoulder" coef="-1"/>
    </fixed>
    <fixed name="elbow_spring" stiffness="3000.0" springlength="0 0" limited="false">
      <joint joint="elbow_motor" coef="1"/>
      <joint joint="elbow" coef="-1"/>
    </fixed>
    <fixed name="quill_spring" stiffness="20000.0" springlength="0 0" limited="false">
      <joint joint="quill_motor" coef="1"/>
      <joint joint="quill" coef="-1"/>
    </fixed>
    <fixed name="roll_spring" stiffness="50.0" springlength="0 0" limited="false">
      <joint joint="roll_motor" coef="1"/>
      <joint joint="roll" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="shoulder_motor" joint="shoulder_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-150.0 150.0"/>
    <motor name="elbow_motor" joint="elbow_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-80.0 80.0"/>
    <motor name="quill_motor" joint="quill_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-400.0 400.0"/>
    <motor name="roll_motor" joint="roll_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-10.0 10.0"/>
  </actuator>
</mujoco>
