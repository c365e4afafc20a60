# lerobot-rollout: a pi0.5 trained with train_pi05_spline.yaml (B-spline control points) drives
# ur_ff on the MuJoCo scene in real time with Real-Time Chunking, through lerobot_ff's fixed engine
# (ff_rtc). ur_ff puts each new chunk's points on knots no sample has used yet, so the reference
# stays C2 across chunk seams (docs/EXPERIMENTS.md, "RTC seams").
#
#   lerobot-rollout --config_path=configs/lerobot/sim_rollout_pi05_rtc_spline.yaml \
#       --policy.path=outputs/train/pi05_ff_cube_in_hole_bspline/checkpoints/last/pretrained_model
#
# Compare with LeRobot 0.6.1's own engine: add --inference.type=rtc (same fields). A policy trained
# on pose actions: sim_rollout_pi05_rtc.yaml. Without a GPU add --device=cpu (slow).
#
# RTC settings for a 50-action chunk at 15 fps (3.3 s of actions per chunk). Full pi0.5 with
# guidance is expected to take 0.1-0.3 s per chunk on one GPU (not measured here yet; measure
# yours with benchmarks/gpu_pi05.py), i.e. 2-5 actions:
# - queue_threshold 25: a chunk is requested when 25 actions (1.7 s) are left, so a chunk that is
#   up to 1.7 s late still finds actions queued, and each chunk executes about 25 of its 50 actions;
# - execution_horizon 20: the guided prefix, always covered by real leftover (20 <= 25 - delay, no
#   held rows) and well past the delay (2-5 actions, frozen with weight 1);
# - prefix_attention_schedule EXP: the weights after the frozen actions fall off faster than LINEAR,
#   so the overlap just after the delay follows the previous plan and its end the new observation;
# - max_guidance_weight 10: LeRobot's default clip of the guidance weight.
strategy:
  type: base
robot:
  type: ur_ff
  backend: mujoco
  sim_realtime: true
  action_fps: 15
  reference_mode: spline
  sim_cameras:
    front: [320, 240]
    wrist: [320, 240]
inference:
  type: ff_rtc
  queue_threshold: 25
  rtc:
    execution_horizon: 20
    max_guidance_weight: 10.0
    prefix_attention_schedule: EXP
fps: 15
duration: 30
device: cuda
task: Pick up the cube and insert it into the square hole of the fixture.
play_sounds: false
