"""Forward kinematics of the ROBOTIS OMY-L100 leader arm (pure numpy).

The joint origins and axes, the handle point and the link masses and centres of mass
(``<inertial>`` of link1..link7) are the numbers of ROBOTIS' description, file
``open_manipulator_description/urdf/omy_l100/omy_l100_arm.urdf.xacro`` of
github.com/ROBOTIS-GIT/open_manipulator: main branch at commit
3fd6fa94727f863deec52d4f461f39a5fe4d2b10 (2025-12-12; the file last changed in 83dddc9, 2025-09-04),
the same numbers on the ``feature-urdf`` branch at 29b52de15fead1fcd4856e79e2e534cfe834b91a.
Every joint origin there has ``rpy="0 0 0"``, so a joint transform is a translation followed by a
rotation about the joint axis. Angles in rad, lengths in m.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_ff.trajectory.so3 import rotation_matrix

# (origin xyz in the parent link frame [m], unit axis in the child frame) for joint1..joint6.
JOINT_ORIGINS_M = np.array(
    [
        [0.0, 0.0, 0.094],  # joint1: link0 -> link1
        [0.0, -0.0525, 0.0],  # joint2: link1 -> link2
        [0.0, 0.0, 0.2658],  # joint3: link2 -> link3
        [0.0, 0.0525, 0.222],  # joint4: link3 -> link4
        [0.0, -0.046, 0.0],  # joint5: link4 -> link5
        [0.0, 0.0, 0.0445],  # joint6: link5 -> link6
    ]
)
JOINT_AXES = np.array(
    [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    ]
)
# Handle TCP: the origin of the trigger joint ``rh_r1_joint`` (link6 -> link7), i.e. the grip point,
# with link6's orientation (the trigger's own rotation is the gripper command, not the pose).
HANDLE_TCP_OFFSET_M = np.array([0.0, -0.125, -0.0255])

NUM_ARM_JOINTS = 6

# Mass [kg] and centre of mass [m, own link frame] of link1..link6, then link7 (the trigger, fixed to
# link6 at HANDLE_TCP_OFFSET_M; its own rotation is ignored: 4 g). Numbers of the URDF's <inertial>.
LINK_MASSES_KG = np.array(
    [1.979262e-01, 4.954724200e-01, 9.866013e-02, 2.66872e-02, 2.66872e-02, 1.0912699e-01, 4.0609159e-03]
)
LINK_COMS_M = np.array(
    [
        [-1.5094777e-02, -2.9152531e-03, -5.8029327e-04],
        [-6.6509235e-05, 2.2442703e-03, 1.334962e-01],
        [-1.7428771e-04, 4.9723865e-02, 1.2400449e-01],
        [2.6921263e-05, -3.5455461e-02, 7.5765923e-04],
        [-2.6921263e-05, -7.5765923e-04, 3.3955461e-02],
        [3.7567212e-03, -7.7299588e-02, -3.2079617e-02],
        [-2.6354677e-04, -2.0547867e-03, -8.7853268e-03],
    ]
)
GRAVITY_M_S2 = 9.81  # along -z of the leader base frame (link0), the base standing upright


def forward_kinematics(
    q: np.ndarray, tcp_offset_m: np.ndarray = HANDLE_TCP_OFFSET_M
) -> tuple[np.ndarray, np.ndarray]:
    """Handle TCP position (3,) m and rotation matrix (3, 3) in the leader base frame (link0).

    ``q`` is (6,) joint angles in rad (joint1..joint6, URDF sign convention).
    """
    positions, rotations = link_frames(q)
    return positions[-1] + rotations[-1] @ np.asarray(tcp_offset_m, dtype=float), rotations[-1]


def link_frames(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Origins (6, 3) m and rotation matrices (6, 3, 3) of link1..link6 in the leader base frame
    (each at its joint, so row i is also joint i+1's position) for joint angles ``q`` (6,) rad."""
    q = np.asarray(q, dtype=float)
    if q.shape != (NUM_ARM_JOINTS,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be 6 finite joint angles in rad, got shape {q.shape}: {q}")
    positions = np.empty((NUM_ARM_JOINTS, 3))
    rotations = np.empty((NUM_ARM_JOINTS, 3, 3))
    rotation = np.eye(3)
    position = np.zeros(3)
    for i, (origin, axis, angle) in enumerate(zip(JOINT_ORIGINS_M, JOINT_AXES, q, strict=True)):
        position = position + rotation @ origin
        rotation = rotation @ rotation_matrix(axis * angle)
        positions[i], rotations[i] = position, rotation
    return positions, rotations


def gravity_torques(q: np.ndarray) -> np.ndarray:
    """Joint torques (6,) N·m that hold the arm still against gravity at joint angles ``q`` (6,) rad.

    Jacobian-transpose sum over the link centres of mass: tau_j = sum_i (z_j x (c_i - o_j)) . (m_i g e_z).
    """
    positions, rotations = link_frames(q)
    # Centres of mass in the base frame: link1..link6, then link7 carried by link6.
    coms = positions + np.einsum("ijk,ik->ij", rotations, LINK_COMS_M[:NUM_ARM_JOINTS])
    trigger_com = positions[-1] + rotations[-1] @ (HANDLE_TCP_OFFSET_M + LINK_COMS_M[-1])
    coms = np.vstack([coms, trigger_com])
    owner = np.array([*range(NUM_ARM_JOINTS), NUM_ARM_JOINTS - 1])  # link whose joints move each COM
    axes = np.einsum("ijk,ik->ij", rotations, JOINT_AXES)
    weight = LINK_MASSES_KG * GRAVITY_M_S2  # N, each pulling along -z
    torques = np.zeros(NUM_ARM_JOINTS)
    for j in range(NUM_ARM_JOINTS):
        moved = owner >= j
        lever = np.cross(axes[j], coms[moved] - positions[j])  # (n, 3) m per unit joint rate
        torques[j] = np.dot(lever[:, 2], weight[moved])
    return torques


def handle_pose(q: np.ndarray, tcp_offset_m: np.ndarray = HANDLE_TCP_OFFSET_M) -> np.ndarray:
    """Handle TCP pose (6,) ``[x, y, z, rx, ry, rz]`` (m, rotation vector rad) in the leader base frame."""
    position, rotation = forward_kinematics(q, tcp_offset_m)
    return np.concatenate([position, Rotation.from_matrix(rotation).as_rotvec()])
