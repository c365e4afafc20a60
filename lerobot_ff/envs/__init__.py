"""Gymnasium envs above the ``ur_ff`` robot: ``ff_cube_in_hole`` (:mod:`lerobot_ff.envs.cube_in_hole`)."""
