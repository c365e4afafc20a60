# lerobot-rollout on a UR e-Series (docs/running-a-ur.md). Keep a hand on the emergency stop.
#
#   lerobot-rollout --config_path=configs/lerobot/ur_rollout.yaml --robot.robot_ip=192.168.1.102 \
#       --policy.path=outputs/train/act_ur_cube_in_hole/checkpoints/last/pretrained_model
#
# Robot cameras and fps as in the recording. reference_mode: finite_difference for a policy
# trained on pose actions, spline for one trained on a `lerobot-ff convert`ed dataset.
strategy:
  type: base
robot:
  type: ur_ff
  backend: rtde
  robot_ip: 192.168.1.102
  reference_mode: finite_difference
  action_fps: 30
  gripper: robotiq
  tcp_offset: [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]
  cameras:
    front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}
fps: 30
duration: 60
task: Pick up the cube and insert it into the square hole of the fixture.
