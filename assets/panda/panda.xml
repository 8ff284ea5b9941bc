<!--
  Franka Emika Panda written by the mp_gym project (not a copy of any mesh model).
  Kinematics: the manufacturer's modified (Craig) Denavit-Hartenberg parameters; body i is
  T_i = RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i), written as
  pos = (a_i, -d_i sin(alpha_i), d_i cos(alpha_i)), orientation RotX(alpha_i), hinge about z.
  Limits, inertias, gains and the sources of every number: see ../README.md.
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="panda">
      <joint axis="0 0 1" armature="0.1" damping="0.0"/>
      <position ctrllimited="true"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" rgba="0.95 0.95 0.95 1"/>
      </default>
      <default class="collision">
        <geom group="3" contype="1" conaffinity="1" condim="3" rgba="0.5 0.5 0.9 0.4"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.04" armature="0.01" damping="2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="link0" childclass="panda">
      <geom class="visual" type="cylinder" size="0.065 0.07" pos="0 0 0.07"/>
      <geom class="collision" type="cylinder" size="0.07 0.07" pos="0 0 0.07"/>
      <!-- link 1: a=0, d=0.333, alpha=0 -->
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                  fullinertia="0.70337 0.70661 0.0091170 -0.00013900 0.0067720 0.019169"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom class="visual" type="capsule" fromto="0 0 -0.19 0 0 -0.06" size="0.06"/>
        <geom class="collision" type="capsule" fromto="0 0 -0.19 0 0 -0.06" size="0.065"/>
        <geom class="visual" type="capsule" fromto="0 0.0 0 0 -0.06 0" size="0.06"/>
        <!-- link 2: a=0, d=0, alpha=-pi/2 -->
        <body name="link2" axisangle="1 0 0 -1.5707963267948966" gravcomp="1">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    fullinertia="0.0079620 0.028110 0.025995 -0.0039250 0.010254 0.00070400"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom class="visual" type="capsule" fromto="0 0 -0.06 0 0 0.06" size="0.06"/>
          <geom class="visual" type="capsule" fromto="0 -0.05 0 0 -0.2 0" size="0.06"/>
          <geom class="collision" type="capsule" fromto="0 -0.07 0 0 -0.2 0" size="0.065"/>
          <!-- link 3: a=0, d=0.316, alpha=pi/2 -->
          <body name="link3" pos="0 -0.316 0" axisangle="1 0 0 1.5707963267948966" gravcomp="1">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      fullinertia="0.037242 0.036155 0.010830 -0.0047610 -0.011396 -0.012805"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.13 0 0 -0.02" size="0.06"/>
            <geom class="visual" type="capsule" fromto="0.0825 0 -0.06 0.0825 0 0.0" size="0.055"/>
            <geom class="collision" type="capsule" fromto="0 0 -0.13 0 0 -0.06" size="0.065"/>
            <!-- link 4: a=0.0825, d=0, alpha=pi/2 -->
            <body name="link4" pos="0.0825 0 0" axisangle="1 0 0 1.5707963267948966" gravcomp="1">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        fullinertia="0.025853 0.019552 0.028323 0.0077960 -0.0013320 0.0086410"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom class="visual" type="capsule" fromto="0 0 -0.05 0 0 0.05" size="0.06"/>
              <geom class="visual" type="capsule" fromto="-0.0825 0.08 0 -0.0825 0.2 0" size="0.055"/>
              <geom class="collision" type="capsule" fromto="0 0 -0.04 0 0 0.04" size="0.065"/>
              <geom class="collision" type="capsule" fromto="-0.0825 0.1 0 -0.0825 0.2 0" size="0.06"/>
              <!-- link 5: a=-0.0825, d=0.384, alpha=-pi/2 -->
              <body name="link5" pos="-0.0825 0.384 0" axisangle="1 0 0 -1.5707963267948966" gravcomp="1">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          fullinertia="0.035549 0.029474 0.0086270 -0.0021170 -0.0040370 0.00022900"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom class="visual" type="capsule" fromto="0 0 -0.19 0 0 -0.08" size="0.055"/>
                <geom class="visual" type="capsule" fromto="0 0.08 -0.08 0 0.08 -0.02" size="0.03"/>
                <geom class="collision" type="capsule" fromto="0 0 -0.17 0 0 -0.09" size="0.06"/>
                <!-- link 6: a=0, d=0, alpha=pi/2 -->
                <body name="link6" axisangle="1 0 0 1.5707963267948966" gravcomp="1">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            fullinertia="0.0019640 0.0043540 0.0054330 0.00010900 -0.0011580 0.00034100"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom class="visual" type="capsule" fromto="0 0 -0.04 0 0 0.04" size="0.055"/>
                  <geom class="visual" type="capsule" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <geom class="collision" type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.055"/>
                  <!-- link 7: a=0.088, d=0, alpha=pi/2 -->
                  <body name="link7" pos="0.088 0 0" axisangle="1 0 0 1.5707963267948966" gravcomp="1">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                              fullinertia="0.012516 0.010027 0.0048150 -0.00042800 -0.0011960 -0.00074100"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom class="visual" type="cylinder" size="0.045 0.04" pos="0 0 0.04"/>
                    <geom class="collision" type="cylinder" size="0.045 0.03" pos="0 0 0.05"/>
                    <!-- flange: d=0.107 along z7; Franka Hand mounted at -pi/4 about z -->
                    <body name="hand" pos="0 0 0.107" axisangle="0 0 1 -0.7853981633974483" gravcomp="1">
                      <inertial pos="0 0 0.04" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                      <geom class="visual" type="box" size="0.02 0.1 0.025" pos="0 0 0.03"/>
                      <geom class="collision" type="box" size="0.025 0.1 0.025" pos="0 0 0.03"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.01" rgba="1 0 0 1" group="4"/>
                      <body name="left_finger" pos="0 0 0.0584" gravcomp="1">
                        <inertial pos="0 0.01 0.025" mass="0.015" diaginertia="2.4e-06 2.4e-06 5e-07"/>
                        <joint name="finger_joint1" class="finger"/>
                        <geom class="visual" type="box" size="0.01 0.006 0.027" pos="0 0.006 0.027" rgba="0.2 0.2 0.2 1"/>
                        <geom class="collision" type="box" size="0.01 0.006 0.027" pos="0 0.006 0.027"
                              friction="1.5 0.05 0.001" solref="0.01 1" priority="1"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" gravcomp="1">
                        <inertial pos="0 -0.01 0.025" mass="0.015" diaginertia="2.4e-06 2.4e-06 5e-07"/>
                        <joint name="finger_joint2" class="finger" axis="0 -1 0"/>
                        <geom class="visual" type="box" size="0.01 0.006 0.027" pos="0 -0.006 0.027" rgba="0.2 0.2 0.2 1"/>
                        <geom class="collision" type="box" size="0.01 0.006 0.027" pos="0 -0.006 0.027"
                              friction="1.5 0.05 0.001" solref="0.01 1" priority="1"/>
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

  <contact>
    <exclude body1="link0" body2="link1"/>
    <exclude body1="link0" body2="link2"/>
    <exclude body1="link1" body2="link3"/>
    <exclude body1="link2" body2="link4"/>
    <exclude body1="link3" body2="link5"/>
    <exclude body1="link4" body2="link6"/>
    <exclude body1="link5" body2="link7"/>
    <exclude body1="link6" body2="hand"/>
    <exclude body1="link5" body2="hand"/>
    <exclude body1="link7" body2="left_finger"/>
    <exclude body1="link7" body2="right_finger"/>
    <exclude body1="left_finger" body2="right_finger"/>
  </contact>

  <tendon>
    <!-- gripper opening (m) = sum of both finger travels -->
    <fixed name="gripper_width">
      <joint joint="finger_joint1" coef="1"/>
      <joint joint="finger_joint2" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <joint joint1="finger_joint1" joint2="finger_joint2" polycoef="0 1 0 0 0" solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="actuator1" joint="joint1" class="panda" kp="4500" kv="450" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <position name="actuator2" joint="joint2" class="panda" kp="4500" kv="450" ctrlrange="-1.7628 1.7628" forcerange="-87 87"/>
    <position name="actuator3" joint="joint3" class="panda" kp="3500" kv="350" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
    <position name="actuator4" joint="joint4" class="panda" kp="3500" kv="350" ctrlrange="-3.0718 -0.0698" forcerange="-87 87"/>
    <position name="actuator5" joint="joint5" class="panda" kp="2000" kv="200" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <position name="actuator6" joint="joint6" class="panda" kp="2000" kv="200" ctrlrange="-0.0175 3.7525" forcerange="-12 12"/>
    <position name="actuator7" joint="joint7" class="panda" kp="2000" kv="200" ctrlrange="-2.8973 2.8973" forcerange="-12 12"/>
    <!-- one gripper actuator: target opening width 0..0.08 m; kp * 0.08 m = 64 N stays inside
         the 140 N peak force, so the force never saturates (a clamped force with the implicit
         kv damping chatters) -->
    <position name="gripper" tendon="gripper_width" class="panda" kp="800" kv="10" ctrlrange="0 0.08" forcerange="-140 140"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 -1.5707963267948966 0 1.5707963267948966 -0.7853981633974483 0.04 0.04"
         ctrl="0 0 0 -1.5707963267948966 0 1.5707963267948966 -0.7853981633974483 0.08"/>
  </keyframe>
</mujoco>
