<!--
  The paper's cube-in-hole task (lerobot-ff). World frame = UR base frame; the robot stands on the
  table top (z = 0).

  Cube: 40 mm, 50 g, with contacts as stiff as the gripper pads' (softer ones let a grasped cube
  creep millimetres along the pads during fast transfers). Fixture: a 20 mm plate whose top is 0.15 m above the table, with a square
  hole 41 mm wide: 1 mm clearance IN TOTAL (0.5 mm per side), the paper's "1 mm margin"; the
  hole's edge has a 1 mm x 45 deg chamfer, so a cube within about 1.5 mm of the axis is guided in
  by the contact (if the robot is compliant enough to follow) and one further off jams. The plate
  stands on four legs. Under the hole a cone (apex 85 mm high, 12 mm off the hole axis towards +x)
  on a drum (radius 100 mm, 30 mm high, around the legs' feet) deflects a cube that falls through
  towards -x, out between the two western legs; it slides off the drum's edge, too high to lean
  on, and comes to rest flat on the table 0.165-0.22 m from the hole axis, clear of the plate and
  the drum for the gripper. The simulation driver
  turns this cone about the hole axis (its compiled geom pos and quat; MuJoCo re-centres meshes) at
  every scene reset and whenever a cube enters the hole from above, so each drop leaves through a
  randomly chosen gap between the legs, in a random direction near that gap's middle
  (lerobot_ff.sim.scene.CONE_EXIT_SPREAD). The hole is at (0.15, 0.5) and
  lerobot_ff.sim.scene reads every dimension it needs from this model (geom sizes and positions),
  so the numbers here are the only copy.

  Rendering: no shadows, no reflections, no skybox texture and no multisampling (offsamples 0,
  three times faster with software EGL); cameras "front" (fixed) and "wrist" (in ur5e.xml, on the
  gripper).
-->
<mujoco model="ff_cube_in_hole">
  <include file="ur5e.xml"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>

  <asset>
    <material name="table" rgba="0.55 0.45 0.35 1" specular="0" reflectance="0"/>
    <material name="fixture" rgba="0.85 0.85 0.8 1" specular="0.1" reflectance="0"/>
    <material name="cone" rgba="0.9 0.6 0.2 1" specular="0.1" reflectance="0"/>
    <material name="cube" rgba="0.8 0.1 0.1 1" specular="0.1" reflectance="0"/>
    <mesh name="cone" vertex="0.012 0 0.085
      0.1 0 0.03  0.0966 0.0259 0.03  0.0866 0.05 0.03  0.0707 0.0707 0.03  0.05 0.0866 0.03  0.0259 0.0966 0.03
      0 0.1 0.03  -0.0259 0.0966 0.03  -0.05 0.0866 0.03  -0.0707 0.0707 0.03  -0.0866 0.05 0.03  -0.0966 0.0259 0.03
      -0.1 0 0.03  -0.0966 -0.0259 0.03  -0.0866 -0.05 0.03  -0.0707 -0.0707 0.03  -0.05 -0.0866 0.03  -0.0259 -0.0966 0.03
      0 -0.1 0.03  0.0259 -0.0966 0.03  0.05 -0.0866 0.03  0.0707 -0.0707 0.03  0.0866 -0.05 0.03  0.0966 -0.0259 0.03
      0.1 0 0  0.0966 0.0259 0  0.0866 0.05 0  0.0707 0.0707 0  0.05 0.0866 0  0.0259 0.0966 0
      0 0.1 0  -0.0259 0.0966 0  -0.05 0.0866 0  -0.0707 0.0707 0  -0.0866 0.05 0  -0.0966 0.0259 0
      -0.1 0 0  -0.0966 -0.0259 0  -0.0866 -0.05 0  -0.0707 -0.0707 0  -0.05 -0.0866 0  -0.0259 -0.0966 0
      0 -0.1 0  0.0259 -0.0966 0  0.05 -0.0866 0  0.0707 -0.0707 0  0.0866 -0.05 0  0.0966 -0.0259 0"/>
  </asset>

  <default>
    <default class="fixture">
      <geom material="fixture" friction="0.3 0.005 0.0001"/>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0.4 1.5" dir="0 0 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <camera name="front" pos="0.05 1.35 0.75" xyaxes="-1 0 0 0 -0.45 0.89" fovy="50"/>

    <geom name="table" type="box" size="0.7 0.6 0.02" pos="0 0.3 -0.02" material="table" friction="0.6 0.005 0.0001"/>

    <body name="fixture" pos="0.15 0.5 0">
      <!-- each side of the hole: a full-height slab (plate_*), a lower rim strip in front of it
           (rim_*, 1 mm wide, 1 mm below the top) and a 45-degree square prism (chamfer_*) whose face
           bevels the edge between them: a 1 mm x 45 deg chamfer around the hole -->
      <geom name="plate_north" type="box" size="0.065 0.02175 0.01" pos="0 0.04325 0.14" class="fixture"/>
      <geom name="plate_south" type="box" size="0.065 0.02175 0.01" pos="0 -0.04325 0.14" class="fixture"/>
      <geom name="plate_east" type="box" size="0.02175 0.0215 0.01" pos="0.04325 0 0.14" class="fixture"/>
      <geom name="plate_west" type="box" size="0.02175 0.0215 0.01" pos="-0.04325 0 0.14" class="fixture"/>
      <geom name="rim_north" type="box" size="0.0215 0.0005 0.0095" pos="0 0.021 0.1395" class="fixture"/>
      <geom name="rim_south" type="box" size="0.0215 0.0005 0.0095" pos="0 -0.021 0.1395" class="fixture"/>
      <geom name="rim_east" type="box" size="0.0005 0.0215 0.0095" pos="0.021 0 0.1395" class="fixture"/>
      <geom name="rim_west" type="box" size="0.0005 0.0215 0.0095" pos="-0.021 0 0.1395" class="fixture"/>
      <geom name="chamfer_north" type="box" size="0.0215 0.000707107 0.000707107" pos="0 0.0215 0.149"
            quat="0.9238795 0.3826834 0 0" class="fixture"/>
      <geom name="chamfer_south" type="box" size="0.0215 0.000707107 0.000707107" pos="0 -0.0215 0.149"
            quat="0.9238795 0.3826834 0 0" class="fixture"/>
      <geom name="chamfer_east" type="box" size="0.000707107 0.0215 0.000707107" pos="0.0215 0 0.149"
            quat="0.9238795 0 0.3826834 0" class="fixture"/>
      <geom name="chamfer_west" type="box" size="0.000707107 0.0215 0.000707107" pos="-0.0215 0 0.149"
            quat="0.9238795 0 0.3826834 0" class="fixture"/>
      <geom name="leg_ne" type="cylinder" size="0.008 0.065" pos="0.057 0.057 0.065" material="fixture"/>
      <geom name="leg_nw" type="cylinder" size="0.008 0.065" pos="-0.057 0.057 0.065" material="fixture"/>
      <geom name="leg_se" type="cylinder" size="0.008 0.065" pos="0.057 -0.057 0.065" material="fixture"/>
      <geom name="leg_sw" type="cylinder" size="0.008 0.065" pos="-0.057 -0.057 0.065" material="fixture"/>
      <!-- slippery (its friction overrides the cube's: priority): a cube that tumbles off the
           apex slides on off the drum instead of stopping on the slope -->
      <geom name="cone" type="mesh" mesh="cone" material="cone" friction="0.1 0.005 0.0001" priority="1"/>
    </body>

    <body name="cube" pos="-0.15 0.5 0.02">
      <freejoint name="cube_joint"/>
      <geom name="cube" type="box" size="0.02 0.02 0.02" mass="0.05" material="cube" friction="0.3 0.005 0.0001"
            condim="4" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    </body>
  </worldbody>
</mujoco>
