<!-- Unitree Aliengo for ConsJump, written from the figures of Unitree's aliengo.urdf (masses, inertias, joint
     offsets, limits). Joint order: FL, FR, RL, RR x (hip, thigh, calf). Torque limits are those of the motors
     (hip/thigh 35.278 Nm, calf 44.4 Nm); they are enforced by ConsJump's actuator kernel, not by MuJoCo, because
     the policy writes joint torques directly. Collision: box trunk, cylinder hips, capsule thighs and calves
     (capsules give at most two contacts with a plane, boxes four), the calf capsule ending 6 cm above the foot
     centre so that near the ground only the sphere feet (r 0.0265 m) touch. -->
<mujoco model="aliengo">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <joint damping="0" armature="0.01" frictionloss="0"/>
    <geom contype="1" conaffinity="1" friction="1.0 0.005 0.0001" condim="3"/>
    <default class="hip">
      <joint axis="1 0 0" range="-1.2217304764 1.2217304764"/>
    </default>
    <default class="thigh">
      <joint axis="0 1 0" range="-1.0471975512 4.18879020479"/>
      <geom type="capsule" size="0.02" fromto="0 0 -0.03 0 0 -0.22"/>
    </default>
    <default class="calf">
      <joint axis="0 1 0" range="-2.77507351067 -0.645771823238"/>
      <geom type="capsule" size="0.012" fromto="0 0 -0.01 0 0 -0.19"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.0265"/>
    </default>
  </default>
  <worldbody>
    <body name="trunk" pos="0 0 0.40">
      <freejoint name="floating_base"/>
      <inertial pos="0.008465 0.004045 -0.000763" mass="9.042"
                fullinertia="0.033260231 0.16117211 0.17460442 -0.000451628 0.000487603 4.8356e-05"/>
      <geom name="trunk" type="box" size="0.3235 0.075 0.056"/>
      <body name="FL_hip" pos="0.2399 0.051 0">
        <joint name="FL_hip_joint" class="hip"/>
        <inertial pos="-0.022191 0.015144 -1.5e-05" mass="1.993"
                  fullinertia="0.002903894 0.004907517 0.005586944 -7.185e-05 -1.262e-06 -1.75e-06"/>
        <geom name="FL_hip" type="cylinder" size="0.046 0.0209" pos="0 0.083 0" quat="0.70710678 0.70710678 0 0"/>
        <body name="FL_thigh" pos="0 0.083 0">
          <joint name="FL_thigh_joint" class="thigh"/>
          <inertial pos="-0.005607 -0.003877 -0.048199" mass="0.639"
                    fullinertia="0.005666803 0.005847229 0.000369811 3.597e-06 0.000491446 1.0086e-05"/>
          <geom name="FL_thigh" class="thigh"/>
          <body name="FL_calf" pos="0 0 -0.25">
            <joint name="FL_calf_joint" class="calf"/>
            <inertial pos="0.002781 6.3e-05 -0.142518" mass="0.207"
                      fullinertia="0.006341369 0.006355157 3.9188e-05 -3e-09 -8.7951e-05 -1.336e-06"/>
            <geom name="FL_calf" class="calf"/>
            <body name="FL_foot" pos="0 0 -0.25">
              <inertial pos="0 0 0" mass="0.06" diaginertia="1.6854e-05 1.6854e-05 1.6854e-05"/>
              <geom name="FL_foot" class="foot"/>
            </body>
          </body>
        </body>
      </body>
      <body name="FR_hip" pos="0.2399 -0.051 0">
        <joint name="FR_hip_joint" class="hip"/>
        <inertial pos="-0.022191 -0.015144 -1.5e-05" mass="1.993"
                  fullinertia="0.002903894 0.004907517 0.005586944 7.185e-05 -1.262e-06 1.75e-06"/>
        <geom name="FR_hip" type="cylinder" size="0.046 0.0209" pos="0 -0.083 0" quat="0.70710678 0.70710678 0 0"/>
        <body name="FR_thigh" pos="0 -0.083 0">
          <joint name="FR_thigh_joint" class="thigh"/>
          <inertial pos="-0.005607 0.003877 -0.048199" mass="0.639"
                    fullinertia="0.005666803 0.005847229 0.000369811 -3.597e-06 0.000491446 -1.0086e-05"/>
          <geom name="FR_thigh" class="thigh"/>
          <body name="FR_calf" pos="0 0 -0.25">
            <joint name="FR_calf_joint" class="calf"/>
            <inertial pos="0.002781 6.3e-05 -0.142518" mass="0.207"
                      fullinertia="0.006341369 0.006355157 3.9188e-05 -3e-09 -8.7951e-05 -1.336e-06"/>
            <geom name="FR_calf" class="calf"/>
            <body name="FR_foot" pos="0 0 -0.25">
              <inertial pos="0 0 0" mass="0.06" diaginertia="1.6854e-05 1.6854e-05 1.6854e-05"/>
              <geom name="FR_foot" class="foot"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.2399 0.051 0">
        <joint name="RL_hip_joint" class="hip"/>
        <inertial pos="0.022191 0.015144 -1.5e-05" mass="1.993"
                  fullinertia="0.002903894 0.004907517 0.005586944 7.185e-05 1.262e-06 -1.75e-06"/>
        <geom name="RL_hip" type="cylinder" size="0.046 0.0209" pos="0 0.083 0" quat="0.70710678 0.70710678 0 0"/>
        <body name="RL_thigh" pos="0 0.083 0">
          <joint name="RL_thigh_joint" class="thigh"/>
          <inertial pos="-0.005607 -0.003877 -0.048199" mass="0.639"
                    fullinertia="0.005666803 0.005847229 0.000369811 3.597e-06 0.000491446 1.0086e-05"/>
          <geom name="RL_thigh" class="thigh"/>
          <body name="RL_calf" pos="0 0 -0.25">
            <joint name="RL_calf_joint" class="calf"/>
            <inertial pos="0.002781 6.3e-05 -0.142518" mass="0.207"
                      fullinertia="0.006341369 0.006355157 3.9188e-05 -3e-09 -8.7951e-05 -1.336e-06"/>
            <geom name="RL_calf" class="calf"/>
            <body name="RL_foot" pos="0 0 -0.25">
              <inertial pos="0 0 0" mass="0.06" diaginertia="1.6854e-05 1.6854e-05 1.6854e-05"/>
              <geom name="RL_foot" class="foot"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.2399 -0.051 0">
        <joint name="RR_hip_joint" class="hip"/>
        <inertial pos="0.022191 -0.015144 -1.5e-05" mass="1.993"
                  fullinertia="0.002903894 0.004907517 0.005586944 -7.185e-05 1.262e-06 1.75e-06"/>
        <geom name="RR_hip" type="cylinder" size="0.046 0.0209" pos="0 -0.083 0" quat="0.70710678 0.70710678 0 0"/>
        <body name="RR_thigh" pos="0 -0.083 0">
          <joint name="RR_thigh_joint" class="thigh"/>
          <inertial pos="-0.005607 0.003877 -0.048199" mass="0.639"
                    fullinertia="0.005666803 0.005847229 0.000369811 -3.597e-06 0.000491446 -1.0086e-05"/>
          <geom name="RR_thigh" class="thigh"/>
          <body name="RR_calf" pos="0 0 -0.25">
            <joint name="RR_calf_joint" class="calf"/>
            <inertial pos="0.002781 6.3e-05 -0.142518" mass="0.207"
                      fullinertia="0.006341369 0.006355157 3.9188e-05 -3e-09 -8.7951e-05 -1.336e-06"/>
            <geom name="RR_calf" class="calf"/>
            <body name="RR_foot" pos="0 0 -0.25">
              <inertial pos="0 0 0" mass="0.06" diaginertia="1.6854e-05 1.6854e-05 1.6854e-05"/>
              <geom name="RR_foot" class="foot"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
