<!-- The flexible-joint arm gantry_pppr for MuJoCo: written by flexjoint_gen 0.1.0 from gantry_pppr.toml. -->
<mujoco model="gantry_pppr">
  <compiler angle="radian" autolimits="false" inertiafromgeom="false"/>
  <option gravity="-9.81 0 0" integrator="RK4" timestep="0.001">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>
  <worldbody>
    <body name="x_travel_link" pos="0 0 0" quat="1.0 0 0 0">
      <joint name="x_travel" type="slide" axis="0 0 1.0" damping="10.0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="20.0" fullinertia="0.8 0.8 1.2 0 0 -2.449293598294706e-17"/>
      <geom type="sphere" size="0.002" mass="0"/>
      <body name="y_carriage_link" pos="0 0 0" quat="0.5 -0.5 -0.5 -0.5">
        <joint name="y_carriage" type="slide" axis="0 0 1.0" damping="5.0" armature="0" limited="false"/>
        <inertial pos="0 0 0" mass="8.0" fullinertia="0.1 0.1 0.1 0 0 3.175897725976503e-35"/>
        <geom type="sphere" size="0.002" mass="0"/>
        <body name="z_quill_link" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865475 0 0">
          <joint name="z_quill" type="slide" axis="0 0 1.0" damping="5.0" armature="0" limited="false"/>
          <inertial pos="0 0 -0.2" mass="3.0" fullinertia="0.04 0.04 0.0015 0 0 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.002" mass="0"/>
          <body name="tool_roll_link" pos="0 0 0.1" quat="1.0 0 0 0">
            <joint name="tool_roll" type="hinge" axis="0 0 1.0" damping="0.01" armature="0" limited="false"/>
            <inertial pos="0.02 0 -0.03" mass="1.0" fullinertia="0.002 0.002 0.002 0 0 0"/>
            <geom type="capsule" fromto="0 0 0 0.02 0 -0.03" size="0.002" mass="0"/>
          </body>
        </body>
      </body>
    </body>
    <body name="x_travel_rotor">
      <joint name="x_travel_motor" type="slide" axis="0 0 -1.0" damping="20.0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.5 0.5 0.5"/>
    </body>
    <body name="y_carriage_rotor">
      <joint name="y_carriage_motor" type="slide" axis="0 0 -1.0" damping="10.0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.5 0.5 0.5"/>
    </body>
    <body name="z_quill_rotor">
      <joint name="z_quill_motor" type="slide" axis="0 0 -1.0" damping="10.0" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.5 0.5 0.5"/>
    </body>
    <body name="tool_roll_rotor">
      <joint name="tool_roll_motor" type="hinge" axis="0 0 1" damping="0.02" armature="0" limited="false"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="x_travel_spring" stiffness="20000.0" springlength="0 0" limited="false">
      <joint joint="x_travel_motor" coef="1"/>
      <joint joint="x_travel" coef="-1"/>
    </fixed>
    <fixed name="y_carriage_spring" stiffness="20000.0" springlength="0 0" limited="false">
      <joint joint="y_carriage_motor" coef="1"/>
      <joint joint="y_carriage" coef="-1"/>
    </fixed>
    <fixed name="z_quill_spring" stiffness="20000.0" springlength="0 0" limited="false">
      <joint joint="z_quill_motor" coef="1"/>
      <joint joint="z_quill" coef="-1"/>
    </fixed>
    <fixed name="tool_roll_spring" stiffness="50.0" springlength="0 0" limited="false">
      <joint joint="tool_roll_motor" coef="1"/>
      <joint joint="tool_roll" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="x_travel_motor" joint="x_travel_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-800.0 800.0"/>
    <motor name="y_carriage_motor" joint="y_carriage_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-400.0 400.0"/>
    <motor name="z_quill_motor" joint="z_quill_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-300.0 300.0"/>
    <motor name="tool_roll_motor" joint="tool_roll_motor" gear="1" ctrllimited="false" forcelimited="true" forcerange="-10.0 10.0"/>
  </actuator>
</mujoco>
