"""Our UR5e model against UR's published DH parameters and against MuJoCo Menagerie's UR5e."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from lerobot_ff.sim.scene import ARM_JOINTS, ROBOT_XML, SCENE_XML  # noqa: E402

# UR5e, UR's "DH parameters for calculations of kinematics and dynamics".
DH_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])  # m
DH_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])  # m
DH_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])  # rad
LINK_MASS = np.array([3.761, 8.058, 2.846, 1.37, 1.3, 0.365])  # kg
LINK_COM = np.array(  # m, in DH frame i
    [
        [0.0, -0.02561, 0.00193],
        [0.2125, 0.0, 0.11336],
        [0.15, 0.0, 0.0265],
        [0.0, -0.0018, 0.01634],
        [0.0, 0.0018, 0.01634],
        [0.0, 0.0, -0.001159],
    ]
)
LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")
# MuJoCo Menagerie's universal_robots_ur5e/ur5e.xml (BSD; not shipped here, meshes not needed): set
# LEROBOT_FF_MENAGERIE_UR5E to its path to cross-check our model's forward kinematics against it.
_MENAGERIE_ENV = os.environ.get("LEROBOT_FF_MENAGERIE_UR5E")
MENAGERIE_XML = Path(_MENAGERIE_ENV) if _MENAGERIE_ENV else None


def dh_frames(q: np.ndarray) -> list[np.ndarray]:
    """4x4 transforms of DH frames 1..6 in the base frame for joint positions q (6,) rad."""
    frames, T = [], np.eye(4)
    for qi, a, d, alpha in zip(q, DH_A, DH_D, DH_ALPHA, strict=True):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        T = T @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
        )
        frames.append(T)
    return frames


def random_configurations(n: int) -> np.ndarray:
    return np.random.default_rng(0).uniform(-np.pi, np.pi, size=(n, 6))


def rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


@pytest.fixture(scope="module")
def robot():
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    qadr = [model.joint(name).qposadr[0] for name in ARM_JOINTS]
    return model, mujoco.MjData(model), qadr


def test_flange_is_ur_dh_frame_6(robot):
    model, data, qadr = robot
    flange = model.site("flange").id
    for q in random_configurations(50):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        T = dh_frames(q)[-1]
        np.testing.assert_allclose(data.site_xpos[flange], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[flange].reshape(3, 3), T[:3, :3], atol=1e-9)


def test_link_masses_and_centres_of_mass_are_urs(robot):
    model, data, qadr = robot
    for q in random_configurations(10):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        for name, T, mass, com in zip(LINKS, dh_frames(q), LINK_MASS, LINK_COM, strict=True):
            body = model.body(name)
            assert body.mass[0] == pytest.approx(mass)
            np.testing.assert_allclose(data.xipos[body.id], T[:3, :3] @ com + T[:3, 3], atol=1e-9)


def test_joint_limits_and_torque_limits_are_ur5es(robot):
    model, _, _ = robot
    for name in ARM_JOINTS:
        limit = np.pi if name == "elbow_joint" else 2 * np.pi
        np.testing.assert_allclose(model.joint(name).range, [-limit, limit], atol=1e-4)
    torque = {a: model.actuator(a).forcerange[1] for a in ("shoulder_pan", "elbow", "wrist_1", "wrist_3")}
    assert torque == {"shoulder_pan": 150.0, "elbow": 150.0, "wrist_1": 28.0, "wrist_3": 28.0}


@pytest.mark.skipif(
    MENAGERIE_XML is None or not MENAGERIE_XML.exists(),
    reason=f"set LEROBOT_FF_MENAGERIE_UR5E to Menagerie's ur5e.xml (now {MENAGERIE_XML})",
)
def test_forward_kinematics_match_menagerie_ur5e(robot):
    """Menagerie's world frame is already UR's base frame (its base body's 180 deg yaw undoes the
    ROS base_link convention) and its attachment_site is UR's tool0, so both fixed transforms are
    the identity; this is asserted, not fitted. Menagerie rounds the link lengths (d1 0.163,
    d4 0.134, d5 = d6 = 0.1, a3 0.392 m), up to 2.1 mm in total, so positions agree to 2.5 mm and
    orientations exactly."""
    xml = MENAGERIE_XML.read_text()
    xml = re.sub(r"<mesh [^>]*/>", "", xml)
    xml = re.sub(r'<geom [^>]*mesh="[^"]*"[^>]*/>', "", xml)
    ref = mujoco.MjModel.from_xml_string(xml)
    ref_data = mujoco.MjData(ref)
    ref_qadr = [ref.joint(name).qposadr[0] for name in ARM_JOINTS]
    ref_site = ref.site("attachment_site").id
    model, data, qadr = robot
    flange = model.site("flange").id
    for q in random_configurations(100):
        ref_data.qpos[ref_qadr] = q
        data.qpos[qadr] = q
        mujoco.mj_kinematics(ref, ref_data)
        mujoco.mj_kinematics(model, data)
        assert np.linalg.norm(data.site_xpos[flange] - ref_data.site_xpos[ref_site]) < 2.5e-3
        R_ours = data.site_xmat[flange].reshape(3, 3)
        R_ref = ref_data.site_xmat[ref_site].reshape(3, 3)
        assert rotation_angle(R_ours.T @ R_ref) < 1e-6


def test_scene_loads_with_cameras_and_wrist_sensor():
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    assert {model.camera(i).name for i in range(model.ncam)} == {"front", "wrist"}
    assert model.sensor("ft_force").type == mujoco.mjtSensor.mjSENS_FORCE
    assert model.sensor("ft_torque").type == mujoco.mjtSensor.mjSENS_TORQUE
    assert model.vis.quality.shadowsize == 0 and model.vis.quality.offsamples == 0  # fast software rendering
