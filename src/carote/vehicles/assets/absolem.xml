<mujoco model="absolem">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" jacobian="sparse" cone="elliptic" impratio="1.0" tolerance="1e-08" noslip_iterations="0"/>
  <default><geom solref="0.01 1"/></default>
  <worldbody>
    <body name="chassis" pos="0.0 0.0 0.1">
      <inertial pos="0.0 0.0 0.035" mass="19.880000000000003" diaginertia="0.1766006666666667 0.45144166666666674 0.5534923333333334"/>
      <freejoint name="chassis"/>
      <geom name="chassis" type="box" size="0.25 0.145 0.075" rgba="0.8 0.55 0.1 1" pos="0.0 0.0 0.035" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
      <body name="track_left" pos="0.0 0.1985 0.0">
        <inertial pos="0.0 0.0 0.0" mass="4.06" diaginertia="0.006024444533333332 0.08844244453333333 0.08674866666666665"/>
        <geom name="track_left" type="box" size="0.25 0.04 0.053399999999999996" rgba="0.8 0.55 0.1 1" pos="0.0 0.0 0.0" contype="0" conaffinity="0" group="1" mass="0"/>
        <body name="track_left_wheel_0" pos="-0.25 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_0" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_0" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_1" pos="-0.17857142857142858 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_1" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_1" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_2" pos="-0.10714285714285715 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_2" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_2" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_3" pos="-0.035714285714285726 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_3" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_3" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_4" pos="0.0357142857142857 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_4" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_4" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_5" pos="0.1071428571428571 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_5" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_5" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_6" pos="0.17857142857142855 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_6" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_6" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_left_wheel_7" pos="0.25 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_left_wheel_7" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_left_wheel_7" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
      </body>
      <body name="flipper_front_left" pos="0.25 0.2685 0.0">
        <inertial pos="0.08 0.0 0.0" mass="0.59" diaginertia="0.0002883133333333334 0.006105996533333334 0.006063516533333334"/>
        <joint name="flipper_front_left" type="hinge" axis="0.0 -1.0 0.0" armature="0.05" damping="0" limited="true" range="-1.745 1.745"/>
        <geom name="flipper_front_left" type="box" size="0.1738 0.025 0.029" rgba="0.8 0.55 0.1 1" pos="0.1738 0.0 0.0" contype="0" conaffinity="0" group="1" mass="0"/>
        <body name="flipper_front_left_wheel_0" pos="0.0869 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="6.309333333333333e-05 0.00010952 6.309333333333333e-05"/>
          <joint name="flipper_front_left_wheel_0" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_left_wheel_0" type="sphere" size="0.074" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_front_left_wheel_1" pos="0.1738 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="4.314333333333333e-05 6.962e-05 4.314333333333333e-05"/>
          <joint name="flipper_front_left_wheel_1" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_left_wheel_1" type="sphere" size="0.059" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_front_left_wheel_2" pos="0.26070000000000004 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="2.769333333333333e-05 3.8719999999999995e-05 2.769333333333333e-05"/>
          <joint name="flipper_front_left_wheel_2" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_left_wheel_2" type="sphere" size="0.044" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_front_left_wheel_3" pos="0.3476 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="1.6743333333333333e-05 1.6819999999999998e-05 1.6743333333333333e-05"/>
          <joint name="flipper_front_left_wheel_3" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_left_wheel_3" type="sphere" size="0.028999999999999998" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
      </body>
      <body name="flipper_rear_left" pos="-0.25 0.2685 0.0">
        <inertial pos="-0.08 0.0 0.0" mass="0.59" diaginertia="0.0002883133333333334 0.006105996533333334 0.006063516533333334"/>
        <joint name="flipper_rear_left" type="hinge" axis="0.0 1.0 0.0" armature="0.05" damping="0" limited="true" range="-1.745 1.745"/>
        <geom name="flipper_rear_left" type="box" size="0.1738 0.025 0.029" rgba="0.8 0.55 0.1 1" pos="-0.1738 0.0 0.0" contype="0" conaffinity="0" group="1" mass="0"/>
        <body name="flipper_rear_left_wheel_0" pos="-0.0869 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="6.309333333333333e-05 0.00010952 6.309333333333333e-05"/>
          <joint name="flipper_rear_left_wheel_0" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_left_wheel_0" type="sphere" size="0.074" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_rear_left_wheel_1" pos="-0.1738 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="4.314333333333333e-05 6.962e-05 4.314333333333333e-05"/>
          <joint name="flipper_rear_left_wheel_1" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_left_wheel_1" type="sphere" size="0.059" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_rear_left_wheel_2" pos="-0.26070000000000004 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="2.769333333333333e-05 3.8719999999999995e-05 2.769333333333333e-05"/>
          <joint name="flipper_rear_left_wheel_2" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_left_wheel_2" type="sphere" size="0.044" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_rear_left_wheel_3" pos="-0.3476 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="1.6743333333333333e-05 1.6819999999999998e-05 1.6743333333333333e-05"/>
          <joint name="flipper_rear_left_wheel_3" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_left_wheel_3" type="sphere" size="0.028999999999999998" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
      </body>
      <body name="track_right" pos="0.0 -0.1985 0.0">
        <inertial pos="0.0 0.0 0.0" mass="4.06" diaginertia="0.006024444533333332 0.08844244453333333 0.08674866666666665"/>
        <geom name="track_right" type="box" size="0.25 0.04 0.053399999999999996" rgba="0.8 0.55 0.1 1" pos="0.0 0.0 0.0" contype="0" conaffinity="0" group="1" mass="0"/>
        <body name="track_right_wheel_0" pos="-0.25 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_0" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_0" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_1" pos="-0.17857142857142858 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_1" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_1" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_2" pos="-0.10714285714285715 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_2" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_2" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_3" pos="-0.035714285714285726 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_3" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_3" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_4" pos="0.0357142857142857 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_4" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_4" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_5" pos="0.1071428571428571 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_5" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_5" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_6" pos="0.17857142857142855 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_6" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_6" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="track_right_wheel_7" pos="0.25 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.25" diaginertia="0.0006283958333333333 0.000990125 0.0006283958333333333"/>
          <joint name="track_right_wheel_7" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="track_right_wheel_7" type="sphere" size="0.089" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
      </body>
      <body name="flipper_front_right" pos="0.25 -0.2685 0.0">
        <inertial pos="0.08 0.0 0.0" mass="0.59" diaginertia="0.0002883133333333334 0.006105996533333334 0.006063516533333334"/>
        <joint name="flipper_front_right" type="hinge" axis="0.0 -1.0 0.0" armature="0.05" damping="0" limited="true" range="-1.745 1.745"/>
        <geom name="flipper_front_right" type="box" size="0.1738 0.025 0.029" rgba="0.8 0.55 0.1 1" pos="0.1738 0.0 0.0" contype="0" conaffinity="0" group="1" mass="0"/>
        <body name="flipper_front_right_wheel_0" pos="0.0869 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="6.309333333333333e-05 0.00010952 6.309333333333333e-05"/>
          <joint name="flipper_front_right_wheel_0" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_right_wheel_0" type="sphere" size="0.074" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_front_right_wheel_1" pos="0.1738 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="4.314333333333333e-05 6.962e-05 4.314333333333333e-05"/>
          <joint name="flipper_front_right_wheel_1" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_right_wheel_1" type="sphere" size="0.059" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_front_right_wheel_2" pos="0.26070000000000004 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="2.769333333333333e-05 3.8719999999999995e-05 2.769333333333333e-05"/>
          <joint name="flipper_front_right_wheel_2" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_right_wheel_2" type="sphere" size="0.044" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_front_right_wheel_3" pos="0.3476 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="1.6743333333333333e-05 1.6819999999999998e-05 1.6743333333333333e-05"/>
          <joint name="flipper_front_right_wheel_3" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_front_right_wheel_3" type="sphere" size="0.028999999999999998" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
      </body>
      <body name="flipper_rear_right" pos="-0.25 -0.2685 0.0">
        <inertial pos="-0.08 0.0 0.0" mass="0.59" diaginertia="0.0002883133333333334 0.006105996533333334 0.006063516533333334"/>
        <joint name="flipper_rear_right" type="hinge" axis="0.0 1.0 0.0" armature="0.05" damping="0" limited="true" range="-1.745 1.745"/>
        <geom name="flipper_rear_right" type="box" size="0.1738 0.025 0.029" rgba="0.8 0.55 0.1 1" pos="-0.1738 0.0 0.0" contype="0" conaffinity="0" group="1" mass="0"/>
        <body name="flipper_rear_right_wheel_0" pos="-0.0869 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="6.309333333333333e-05 0.00010952 6.309333333333333e-05"/>
          <joint name="flipper_rear_right_wheel_0" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_right_wheel_0" type="sphere" size="0.074" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_rear_right_wheel_1" pos="-0.1738 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="4.314333333333333e-05 6.962e-05 4.314333333333333e-05"/>
          <joint name="flipper_rear_right_wheel_1" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_right_wheel_1" type="sphere" size="0.059" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_rear_right_wheel_2" pos="-0.26070000000000004 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="2.769333333333333e-05 3.8719999999999995e-05 2.769333333333333e-05"/>
          <joint name="flipper_rear_right_wheel_2" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_right_wheel_2" type="sphere" size="0.044" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
        <body name="flipper_rear_right_wheel_3" pos="-0.3476 0.0 0.0">
          <inertial pos="0.0 0.0 0.0" mass="0.04" diaginertia="1.6743333333333333e-05 1.6819999999999998e-05 1.6743333333333333e-05"/>
          <joint name="flipper_rear_right_wheel_3" type="hinge" axis="0.0 1.0 0.0" armature="0.001" damping="0"/>
          <geom name="flipper_rear_right_wheel_3" type="sphere" size="0.028999999999999998" rgba="0.15 0.15 0.15 1" pos="0.0 0.0 0.0" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" group="0" mass="0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="wheel_track_left_wheel_0" joint="track_left_wheel_0" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_1" joint="track_left_wheel_1" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_2" joint="track_left_wheel_2" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_3" joint="track_left_wheel_3" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_4" joint="track_left_wheel_4" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_5" joint="track_left_wheel_5" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_6" joint="track_left_wheel_6" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_left_wheel_7" joint="track_left_wheel_7" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <motor name="flipper_front_left" joint="flipper_front_left" ctrllimited="true" ctrlrange="-25.0 25.0"/>
    <velocity name="wheel_flipper_front_left_wheel_0" joint="flipper_front_left_wheel_0" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_front_left_wheel_1" joint="flipper_front_left_wheel_1" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_front_left_wheel_2" joint="flipper_front_left_wheel_2" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_front_left_wheel_3" joint="flipper_front_left_wheel_3" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <motor name="flipper_rear_left" joint="flipper_rear_left" ctrllimited="true" ctrlrange="-25.0 25.0"/>
    <velocity name="wheel_flipper_rear_left_wheel_0" joint="flipper_rear_left_wheel_0" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_rear_left_wheel_1" joint="flipper_rear_left_wheel_1" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_rear_left_wheel_2" joint="flipper_rear_left_wheel_2" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_rear_left_wheel_3" joint="flipper_rear_left_wheel_3" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_0" joint="track_right_wheel_0" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_1" joint="track_right_wheel_1" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_2" joint="track_right_wheel_2" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_3" joint="track_right_wheel_3" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_4" joint="track_right_wheel_4" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_5" joint="track_right_wheel_5" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_6" joint="track_right_wheel_6" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_track_right_wheel_7" joint="track_right_wheel_7" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <motor name="flipper_front_right" joint="flipper_front_right" ctrllimited="true" ctrlrange="-25.0 25.0"/>
    <velocity name="wheel_flipper_front_right_wheel_0" joint="flipper_front_right_wheel_0" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_front_right_wheel_1" joint="flipper_front_right_wheel_1" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_front_right_wheel_2" joint="flipper_front_right_wheel_2" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_front_right_wheel_3" joint="flipper_front_right_wheel_3" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <motor name="flipper_rear_right" joint="flipper_rear_right" ctrllimited="true" ctrlrange="-25.0 25.0"/>
    <velocity name="wheel_flipper_rear_right_wheel_0" joint="flipper_rear_right_wheel_0" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_rear_right_wheel_1" joint="flipper_rear_right_wheel_1" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_rear_right_wheel_2" joint="flipper_rear_right_wheel_2" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
    <velocity name="wheel_flipper_rear_right_wheel_3" joint="flipper_rear_right_wheel_3" kv="20.0" forcelimited="true" forcerange="-20.0 20.0"/>
  </actuator>
</mujoco>
