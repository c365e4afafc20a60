# LeRobot's async robot_client beside a UR e-Series, the policy on a GPU machine
# (docs/async-inference.md). Keep a hand on the emergency stop.
#
#   GPU machine (LeRobot with the async extra; lerobot-ff is not needed there):
#     python -m lerobot.async_inference.policy_server --host=0.0.0.0 --port=8080 --fps=30
#   UR control PC (lerobot-ff installed):
#     python -m lerobot.async_inference.robot_client --config_path=configs/lerobot/ur_async_client.yaml \
#         --server_address=<gpu machine>:8080 \
#         --pretrained_name_or_path=outputs/train/act_ur_cube_in_hole/checkpoints/last/pretrained_model \
#         --robot.policy_provenance=<that folder's lerobot_ff.json copied to this PC>
#
# fps is the robot's action_fps (ur_ff refuses another) and the recording's. The policy path is read
# on the server; the policy guard reads its provenance here (docs/running-a-ur.md). Robot settings
# as in ur_rollout.yaml.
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
policy_type: act
pretrained_name_or_path: outputs/train/act_ur_cube_in_hole/checkpoints/last/pretrained_model
server_address: 127.0.0.1:8080
policy_device: cuda
actions_per_chunk: 50
chunk_size_threshold: 0.5
aggregate_fn_name: average
task: Pick up the cube and insert it into the square hole of the fixture.
