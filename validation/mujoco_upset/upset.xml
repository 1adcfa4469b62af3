<mujoco model="lateral_upset">
  <compiler angle="radian"/>
  <option timestep="0.00025" gravity="0 0 -9.80665" integrator="Euler" cone="elliptic" jacobian="dense">
    <flag energy="enable" eulerdamp="disable"/>
  </option>
  <worldbody>
    <geom name="ground" type="plane" size="30 30 0.1" pos="0 -0.0002079116908 -0.0009781476007" euler="-0.2094395102 0 0"
          contype="1" conaffinity="1" friction="2.0 0 0"/>
    <body name="tractor" pos="0 0 0">
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <joint name="slide_z" type="slide" axis="0 0 1"/>
      <joint name="roll" type="hinge" axis="1 0 0" pos="0 0 0" ref="0"/>
      <inertial pos="0 -0.688 0.6" mass="1478" diaginertia="223.75 1037.25 1037.25"/>
      <geom name="P1" type="sphere" size="0.001" pos="0 -0 0" contype="1" conaffinity="1" condim="3" priority="1" friction="2 0 0" solref="0.002 2" solimp="0.95 0.99 0.001 0.5 2" mass="0"/>
      <geom name="P2" type="sphere" size="0.001" pos="0 -0 0.86" contype="1" conaffinity="1" condim="3" priority="1" friction="2 0 0" solref="0.002 2" solimp="0.95 0.99 0.001 0.5 2" mass="0"/>
      <geom name="P3" type="sphere" size="0.001" pos="0 -0.14 2.14" contype="1" conaffinity="1" condim="3" priority="1" friction="2 0 0" solref="0.002 2" solimp="0.95 0.99 0.001 0.5 2" mass="0"/>
 
      <site name="imu" pos="-0.538 -0.688 0.43"/>
    </body>
    
  </worldbody>
  <equality>
    <joint name="hold" joint1="roll" polycoef="-0.8623417766 0 0 0 0" solref="0.004 1"/>
  </equality>
  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="acc" site="imu"/>
  </sensor>
</mujoco>
