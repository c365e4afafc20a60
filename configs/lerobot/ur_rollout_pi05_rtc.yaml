# lerobot-rollout on a UR e-Series: a pi0.5 trained with train_pi05_pose.yaml, Real-Time Chunking
# through lerobot_ff's fixed engine (ff_rtc). Keep a hand on the emergency stop.
#
#   lerobot-rollout --config_path=configs/lerobot/ur_rollout_pi05_rtc.yaml --robot.robot_ip=192.168.1.102 \
#       --policy.path=outputs/train/pi05_ur_cube_in_hole/checkpoints/last/pretrained_model
#
# Compare with LeRobot 0.6.1's own engine: add --inference.type=rtc (same fields). A policy trained
# on converted splines: ur_rollout_pi05_rtc_spline.yaml. Cameras and fps as in ur_record.yaml.
#
# RTC settings for a 50-action chunk at 30 fps (1.7 s of actions per chunk). Full pi0.5 with
# guidance is expected to take 0.1-0.3 s per chunk on one GPU (not measured here yet; measure
# yours with benchmarks/gpu_pi05.py), i.e. 3-9 actions:
# - queue_threshold 25: a chunk is requested when 25 actions (0.83 s) are left, about 3x the
#   expected latency, so the queue does not run dry; each chunk executes about 25 of its actions;
# - execution_horizon 15: the guided prefix, covered by real leftover (15 <= 25 - delay) and past
#   the delay (3-9 actions, frozen with weight 1);
# - prefix_attention_schedule EXP: the weights after the frozen actions fall off faster than LINEAR,
#   so the overlap just after the delay follows the previous plan and its end the new observation;
# - max_guidance_weight 10: LeRobot's default clip of the guidance weight.
strategy:
  type: base
robot:
  type: ur_ff
  backend: rtde
  robot_ip: 192.168.1.102
  reference_mode: finite_difference
  interpolation: linear
  action_fps: 30
  gripper: robotiq
  tcp_offset: [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]
  cameras:
    front: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}
inference:
  type: ff_rtc
  queue_threshold: 25
  rtc:
    execution_horizon: 15
    max_guidance_weight: 10.0
    prefix_attention_schedule: EXP
fps: 30
duration: 60
device: cuda
task: Pick up the cube and insert it into the square hole of the fixture.
