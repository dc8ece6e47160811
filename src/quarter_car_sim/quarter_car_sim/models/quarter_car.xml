<!-- Multi-body quarter car: sprung mass on a vertical guide, double-wishbone linkage,
     strut between body and lower arm, contact tire on a road driven as a mocap body.

     A complete model that loads by itself (mujoco.MjModel.from_xml_path, MuJoCo's viewer)
     at the nominal values of config/vehicle/mujoco_geometry.yaml and
     config/vehicle/renault_scenic.yaml, rounded. The plant backend loads it with
     mujoco.MjSpec and sets, by element name, every value that depends on the geometry file
     and the vehicle (quarter_car_sim.models.quarter_car_model: positions, masses,
     inertias, arm lengths, end-stop range, time constants, tire radius, friction)
     before compiling; what it does not set (the structure, the names, the display sizes
     and colours, the chassis inertia, the soft-constraint shapes) is read from here.

     Every geom is excluded from automatic collisions; the tire-road contact is the
     explicit pair below, whose solref and solreffriction are calibrated after compilation
     (mass-normalized from k_t and the tire dampings). Without a strut force (ctrl 0) the
     body rests on its bump stop. -->
<mujoco model="quarter_car_double_wishbone">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.65 1"/>
    <joint armature="0" damping="0" frictionloss="0"/>
  </default>
  <worldbody>
    <body name="road" mocap="true" pos="0 0.75 0">
      <geom name="road" type="box" size="2 1 0.1" pos="0 0 -0.1" rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="chassis" pos="0 0 0.283375">
      <joint name="chassis_guide" type="slide" axis="0 0 1"/>
      <inertial pos="0 0.15 0.25" mass="315" diaginertia="30 20 40"/>
      <geom name="chassis" type="box" size="0.4 0.25 0.08" pos="0 0.25 0.55" rgba="0.2 0.4 0.8 0.5"/>
      <site name="strut_top" pos="0 0.53 0.52" size="0.015"/>
      <body name="lower_arm" pos="0 0.3 -0.12">
        <joint name="lower_arm_pivot" type="hinge" axis="1 0 0" limited="true"
               range="-0.131717 0.229089" solreflimit="0.002 1" solimplimit="0.99 0.999 0.001 0.5 2"/>
        <inertial pos="0 0.19 -0.015" mass="4.125" diaginertia="0.0499569 0.0004125 0.0499569"/>
        <geom name="lower_arm" type="capsule" size="0.02" fromto="0 0 0 0 0.38 -0.03"/>
        <site name="strut_bottom" pos="0 0.26 -0.02" size="0.015"/>
        <body name="upright" pos="0 0.38 -0.03">
          <joint name="lower_ball_joint" type="hinge" axis="1 0 0"/>
          <inertial pos="0 -0.02 0.16" mass="10.5" diaginertia="0.09101 0.09101 0.0105"/>
          <geom name="upright" type="capsule" size="0.025" fromto="0 0 0 0 -0.04 0.32"/>
          <geom name="spindle" type="capsule" size="0.02" fromto="0 0 0 0 0.07 0.15"/>
          <body name="wheel" pos="0 0.07 0.15">
            <inertial pos="0 0 0" mass="21" diaginertia="0.6615 1.134 0.6615"/>
            <geom name="tire" type="sphere" size="0.3" rgba="0.1 0.1 0.1 0.3"/>
            <geom name="tire_visual" type="cylinder" size="0.3 0.1" euler="1.5707963 0 0"
                  group="1" rgba="0.1 0.1 0.1 1"/>
          </body>
        </body>
      </body>
      <body name="upper_arm" pos="0 0.42 0.17">
        <joint name="upper_arm_pivot" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0.11 0" mass="1.875" diaginertia="0.0075725 0.0001875 0.0075725"/>
        <geom name="upper_arm" type="capsule" size="0.015" fromto="0 0 0 0 0.22 0"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- Upper ball joint: closes the four-bar loop (body, lower arm, upright, upper arm). -->
    <connect name="upper_ball_joint" body1="upper_arm" body2="upright" anchor="0 0.22 0"
             solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <tendon>
    <spatial name="strut">
      <site site="strut_top"/>
      <site site="strut_bottom"/>
    </spatial>
  </tendon>
  <actuator>
    <!-- The whole strut force (preload, spring, damper, actuator), set every step. -->
    <motor name="strut_force" tendon="strut" gear="1"/>
  </actuator>
  <contact>
    <pair name="tire_road" geom1="tire" geom2="road" condim="3" friction="1 1 0.005 0.0001 0.0001"
          solref="-3177 -0.764" solreffriction="-1 -45.8" solimp="0.01 0.01 0.001 0.5 2"/>
  </contact>
</mujoco>
