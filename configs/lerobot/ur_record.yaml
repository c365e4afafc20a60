# lerobot-record on a UR e-Series with the OMY-L100 leader arm (docs/running-a-ur.md, docs/omy-l100.md).
#
#   lerobot-record --config_path=configs/lerobot/ur_record.yaml \
#       --robot.robot_ip=192.168.1.102 --teleop.port=/dev/serial/by-id/usb-FTDI_... \
#       --dataset.repo_id=<user>/ur_cube_in_hole --dataset.root=outputs/datasets/ur_cube_in_hole
#
# Stream mode: the leader's sampling thread feeds the 500 Hz reference directly (the dataset's
# actions are the leader's pose at each frame); each episode's control-rate log, saved into
# <dataset.root>/meta/ff_telemetry, lets `lerobot-ff convert` fit the spline action space on what
# the controller really tracked.
robot:
  type: ur_ff
  backend: rtde
  robot_ip: 192.168.1.102
  reference_mode: stream
  action_fps: 30
  gripper: robotiq
  tcp_offset: [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]
  cameras:
    front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}
teleop:
  type: omy_l100
  id: leader
dataset:
  repo_id: local/ur_cube_in_hole
  root: outputs/datasets/ur_cube_in_hole
  no_stamp: true
  single_task: Pick up the cube and insert it into the square hole of the fixture.
  fps: 30
  episode_time_s: 30
  reset_time_s: 15
  num_episodes: 50
  push_to_hub: false
