# lerobot-record on the MuJoCo cube-in-hole scene, driven by the scripted operator.
#
#   lerobot-record --config_path=configs/lerobot/sim_record.yaml \
#       --dataset.root=outputs/datasets/ff_cube_in_hole
#
# The robot runs its 500 Hz control thread against the simulation in real time (sim_realtime), so
# LeRobot's record loop sees it like hardware. Keep dataset.fps = robot.action_fps = teleop.rate_hz:
# the operator publishes one target per frame and the reference's period is 1 / action_fps.
# The robot saves each episode's control-rate log into <dataset.root>/meta/ff_telemetry, where
# `lerobot-ff convert` finds it; the dataset root must not exist yet.
robot:
  type: ur_ff
  backend: mujoco
  sim_realtime: true
  action_fps: 15
  reference_mode: finite_difference
  interpolation: linear
  sim_cameras:
    front: [320, 240]
    wrist: [320, 240]
teleop:
  type: ff_scripted
  rate_hz: 15
  action_space: pose
dataset:
  repo_id: local/ff_cube_in_hole
  root: outputs/datasets/ff_cube_in_hole
  no_stamp: true
  single_task: Pick up the cube and insert it into the square hole of the fixture.
  fps: 15
  episode_time_s: 20
  reset_time_s: 0
  num_episodes: 10
  push_to_hub: false
play_sounds: false
