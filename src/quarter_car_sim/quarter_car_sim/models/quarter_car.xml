<!-- Multi-body quarter car: sprung mass on a vertical guide, double-wishbone linkage,
     strut between body and lower arm, contact tire on a road driven as a mocap body.
     Template: the $$name placeholders are filled in by quarter_car_sim.models.mujoco_backend from
     config/vehicle/mujoco_geometry.yaml and the vehicle file. Every geom is excluded from
     automatic collisions; the tire-road contact is the explicit pair below, whose solref,
     solreffriction and solimp are calibrated after compilation (mass-normalized). -->
<mujoco model="quarter_car_double_wishbone">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="$timestep_s" gravity="0 0 -$gravity_m_s2" integrator="implicitfast" cone="elliptic"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.65 1"/>
    <joint armature="0" damping="0" frictionloss="0"/>
  </default>
  <worldbody>
    <body name="road" mocap="true" pos="0 $wheel_y_m 0">
      <geom name="road" type="box" size="2 1 0.1" pos="0 0 -0.1" rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="chassis" pos="0 0 $wheel_centre_height_m">
      <joint name="chassis_guide" type="slide" axis="0 0 1"/>
      <inertial pos="0 $chassis_com_y_m 0.25" mass="$sprung_mass_kg" diaginertia="30 20 40"/>
      <geom name="chassis" type="box" size="0.4 0.25 0.08" pos="0 0.25 0.55" rgba="0.2 0.4 0.8 0.5"/>
      <site name="strut_top" pos="0 $strut_top_y_m $strut_top_z_m" size="0.015"/>
      <body name="lower_arm" pos="0 $lower_inner_y_m $lower_inner_z_m">
        <joint name="lower_arm_pivot" type="hinge" axis="1 0 0" limited="true"
               range="$lower_arm_min_rad $lower_arm_max_rad" solreflimit="$end_stop_tc_s 1"
               solimplimit="0.99 0.999 0.001 0.5 2"/>
        <inertial pos="0 $lower_arm_com_y_m $lower_arm_com_z_m" mass="$lower_arm_kg"
                  diaginertia="$lower_arm_ixx $lower_arm_iyy $lower_arm_ixx"/>
        <geom name="lower_arm" type="capsule" size="0.02" fromto="0 0 0 0 $lower_arm_dy_m $lower_arm_dz_m"/>
        <site name="strut_bottom" pos="0 $strut_bottom_dy_m $strut_bottom_dz_m" size="0.015"/>
        <body name="upright" pos="0 $lower_arm_dy_m $lower_arm_dz_m">
          <joint name="lower_ball_joint" type="hinge" axis="1 0 0"/>
          <inertial pos="0 $upright_com_y_m $upright_com_z_m" mass="$upright_kg"
                    diaginertia="$upright_ixx $upright_ixx $upright_izz"/>
          <geom name="upright" type="capsule" size="0.025" fromto="0 0 0 0 $upright_dy_m $upright_dz_m"/>
          <geom name="spindle" type="capsule" size="0.02" fromto="0 0 0 0 $wheel_dy_m $wheel_dz_m"/>
          <body name="wheel" pos="0 $wheel_dy_m $wheel_dz_m">
            <inertial pos="0 0 0" mass="$wheel_kg" diaginertia="$wheel_ixx $wheel_iyy $wheel_ixx"/>
            <geom name="tire" type="sphere" size="$tire_radius_m" rgba="0.1 0.1 0.1 0.3"/>
            <geom name="tire_visual" type="cylinder" size="$tire_radius_m 0.1" euler="1.5707963 0 0"
                  group="1" rgba="0.1 0.1 0.1 1"/>
          </body>
        </body>
      </body>
      <body name="upper_arm" pos="0 $upper_inner_y_m $upper_inner_z_m">
        <joint name="upper_arm_pivot" type="hinge" axis="1 0 0"/>
        <inertial pos="0 $upper_arm_com_y_m $upper_arm_com_z_m" mass="$upper_arm_kg"
                  diaginertia="$upper_arm_ixx $upper_arm_iyy $upper_arm_ixx"/>
        <geom name="upper_arm" type="capsule" size="0.015" fromto="0 0 0 0 $upper_arm_dy_m $upper_arm_dz_m"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- Upper ball joint: closes the four-bar loop (body, lower arm, upright, upper arm). -->
    <connect name="upper_ball_joint" body1="upper_arm" body2="upright" anchor="0 $upper_arm_dy_m $upper_arm_dz_m"
             solref="$loop_tc_s 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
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
    <pair name="tire_road" geom1="tire" geom2="road" condim="3" friction="$friction $friction 0.005 0.0001 0.0001"
          solref="-1 -1" solreffriction="-1 -1" solimp="$tire_d $tire_d 0.001 0.5 2"/>
  </contact>
</mujoco>
