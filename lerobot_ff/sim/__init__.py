"""MuJoCo simulation of the paper's cube-in-hole task: MJCF assets, scene, and the driver below the
``ur_ff`` robot (the gym env that runs the robot is :mod:`lerobot_ff.envs.cube_in_hole`).

``import lerobot_ff`` does not import this package's driver, so MuJoCo loads only when used.
"""
