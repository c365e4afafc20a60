# lerobot-teleoperate a UR e-Series with the OMY-L100 leader arm, streaming (docs/omy-l100.md).
#
#   lerobot-teleoperate --config_path=configs/lerobot/ur_teleoperate.yaml \
#       --robot.robot_ip=192.168.1.102 --teleop.port=/dev/serial/by-id/usb-FTDI_...
robot:
  type: ur_ff
  backend: rtde
  robot_ip: 192.168.1.102
  reference_mode: stream
  gripper: robotiq
  tcp_offset: [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]
teleop:
  type: omy_l100
  id: leader
fps: 30
