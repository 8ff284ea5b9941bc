<!--
  UR5e-like 6-DoF arm written by the mp_gym project from Universal Robots' published standard
  DH parameters, masses and centres of mass (inertia tensors approximated by capsules/spheres).
  Used to test the bring-your-own-robot path; see ../README.md for sources.
  Standard DH: T_i = RotZ(theta_i) TransZ(d_i) TransX(a_i) RotX(alpha_i); body i+1 sits at
  pos (a_i, 0, d_i) with orientation RotX(alpha_i) in the (rotated) frame of body i.
-->
<mujoco model="ur5e_like">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <default>
    <joint axis="0 0 1" armature="0.1"/>
    <geom contype="1" conaffinity="1" rgba="0.6 0.7 0.8 1"/>
  </default>
  <worldbody>
    <body name="ur_base">
      <geom type="cylinder" size="0.075 0.04" pos="0 0 0.04" rgba="0.3 0.3 0.3 1"/>
        <body name="ur_link1" gravcomp="1">
            <inertial pos="0 -0.00193 0.13689" mass="3.761" diaginertia="0.00541584 0.00541584 0.00541584"/>
            <joint name="ur_joint1" range="-6.283185307179586 6.283185307179586"/>
            <geom type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.06"/>
            <geom type="capsule" fromto="0 0 0.04 0 0 0.1225" size="0.048"/>
            <body name="ur_link2" pos="0 0 0.1625" axisangle="1 0 0 1.5707963267948966" gravcomp="1">
                <inertial pos="-0.2125 0 0.11336" mass="8.058" diaginertia="0.0121877 0.127384 0.127384"/>
                <joint name="ur_joint2" range="-6.283185307179586 6.283185307179586"/>
                <geom type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.055"/>
                <geom type="capsule" fromto="0 0 0 -0.36125 0 0" size="0.044"/>
                <body name="ur_link3" pos="-0.425 0 0" gravcomp="1">
                    <inertial pos="-0.2422 0 0.0265" mass="2.846" diaginertia="0.00288157 0.037922 0.037922"/>
                    <joint name="ur_joint3" range="-3.141592653589793 3.141592653589793"/>
                    <geom type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.045"/>
                    <geom type="capsule" fromto="0 0 0 -0.33337 0 0" size="0.036"/>
                    <body name="ur_link4" pos="-0.3922 0 0" gravcomp="1">
                        <inertial pos="0 -0.01634 0.1315" mass="1.37" diaginertia="0.0008768 0.0008768 0.0008768"/>
                        <joint name="ur_joint4" range="-6.283185307179586 6.283185307179586"/>
                        <geom type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.04"/>
                        <geom type="capsule" fromto="0 0 0.04 0 0 0.0933" size="0.032"/>
                        <body name="ur_link5" pos="0 0 0.1333" axisangle="1 0 0 1.5707963267948966" gravcomp="1">
                            <inertial pos="0 0.01634 0.0979" mass="1.3" diaginertia="0.000832 0.000832 0.000832"/>
                            <joint name="ur_joint5" range="-6.283185307179586 6.283185307179586"/>
                            <geom type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.04"/>
                            <geom type="capsule" fromto="0 0 0.04 0 0 0.0597" size="0.032"/>
                            <body name="ur_link6" pos="0 0 0.0997" axisangle="1 0 0 -1.5707963267948966" gravcomp="1">
                                <inertial pos="0 0 0.098441" mass="0.365" diaginertia="0.00017885 0.00017885 0.00017885"/>
                                <joint name="ur_joint6" range="-6.283185307179586 6.283185307179586"/>
                                <geom type="capsule" fromto="0 0 -0.03 0 0 0.03" size="0.035"/>
                                <geom type="capsule" fromto="0 0 0.04 0 0 0.0596" size="0.028"/>
                                <site name="flange" pos="0 0 0.0996" size="0.01"/>
                            </body>
                        </body>
                    </body>
                </body>
            </body>
        </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="ur_base" body2="ur_link1"/>
    <exclude body1="ur_base" body2="ur_link2"/>
    <exclude body1="ur_link1" body2="ur_link3"/>
    <exclude body1="ur_link3" body2="ur_link5"/>
    <exclude body1="ur_link4" body2="ur_link6"/>
  </contact>
  <actuator>
    <position name="ur_act1" joint="ur_joint1" kp="2000" kv="200" ctrlrange="-6.283185307179586 6.283185307179586" forcerange="-150 150"/>
    <position name="ur_act2" joint="ur_joint2" kp="2000" kv="200" ctrlrange="-6.283185307179586 6.283185307179586" forcerange="-150 150"/>
    <position name="ur_act3" joint="ur_joint3" kp="2000" kv="200" ctrlrange="-3.141592653589793 3.141592653589793" forcerange="-150 150"/>
    <position name="ur_act4" joint="ur_joint4" kp="500" kv="50" ctrlrange="-6.283185307179586 6.283185307179586" forcerange="-28 28"/>
    <position name="ur_act5" joint="ur_joint5" kp="500" kv="50" ctrlrange="-6.283185307179586 6.283185307179586" forcerange="-28 28"/>
    <position name="ur_act6" joint="ur_joint6" kp="500" kv="50" ctrlrange="-6.283185307179586 6.283185307179586" forcerange="-28 28"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0" ctrl="0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0"/>
  </keyframe>
</mujoco>
