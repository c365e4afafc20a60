"""LeRobot's async inference (``lerobot.async_inference.robot_client`` against a ``policy_server``,
possibly on another machine) driving ``ur_ff``: :mod:`lerobot_ff.async_inference.hook` checks the
client's settings against the robot, refuses malformed chunks and stops the robot when the server
is lost. Importing this package is cheap; ``import lerobot_ff`` installs the hook once the client
module is imported (LeRobot 0.6.1 only).
"""
