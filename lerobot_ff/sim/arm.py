"""The simulated arm's Cartesian servo: what a UR controller does with speedL and servoL.

Every physics substep (:meth:`ArmServo.step`) the executed TCP twist either ramps towards the
commanded one at the commanded acceleration (speedL) or is the pose error over the servo's time
constant (servoL). Damped least-squares differential IK at the TCP turns it into joint rates
(scaled into the joint speed limit), which are integrated into the targets of the model's joint
position servos (high-gain PD, gravity compensated) and fed forward through their damping; the
targets never run further than a following error ahead of the joints.

The model must list the arm's six joints and servos first, in order (checked). The caller holds
the driver's lock around every method.
"""

from __future__ import annotations

import numpy as np

from lerobot_ff.sim import scene
from lerobot_ff.sim.headless import mujoco

IK_DAMPING = 1e-2  # m (and rad): damped least squares keeps joint rates bounded near singularities
JOINT_SPEED_LIMIT = np.pi  # rad/s, UR5e: 180 deg/s on every joint
FOLLOWING_ERROR_LIMIT = 0.05  # rad: the servo target never runs further ahead of the joint
STOP_DECELERATION = 10.0  # m/s^2 (and rad/s^2), ur_rtde's speedStop default


def rotvec_to_quat(rotvec: np.ndarray, out: np.ndarray) -> None:
    """``out`` (4,) = the unit quaternion (w, x, y, z) of a rotation vector (3,) rad."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        out[:] = (1.0, 0.0, 0.0, 0.0)
    else:
        mujoco.mju_axisAngle2Quat(out, rotvec / angle, angle)


def site_pose_error(
    out: np.ndarray,
    position: np.ndarray,
    quat: np.ndarray,
    data: mujoco.MjData,
    site: int,
    scratch: np.ndarray,
) -> None:
    """``out`` (6,) = target minus site pose: position (m) and the rotation vector of R_d R^T (rad),
    for the target ``position`` (3,) and unit quaternion ``quat`` (4,); ``scratch`` (2, 4) buffers."""
    mujoco.mju_sub3(out[:3], position, data.site_xpos[site])
    mujoco.mju_mat2Quat(scratch[0], data.site_xmat[site])
    mujoco.mju_negQuat(scratch[1], scratch[0])
    mujoco.mju_mulQuat(scratch[0], quat, scratch[1])
    mujoco.mju_quat2Vel(out[3:], scratch[0], 1.0)


def arm_jacobian(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    site: int,
    buffers: tuple[np.ndarray, np.ndarray],
    out: np.ndarray,
) -> None:
    """``out`` (6, 6) = the site's Jacobian over the arm's six joints, rows [v; w];
    ``buffers`` the (3, nv) position and rotation Jacobians mj_jacSite fills."""
    mujoco.mj_jacSite(model, data, buffers[0], buffers[1], site)
    out[:3], out[3:] = buffers[0][:, :6], buffers[1][:, :6]


IK_ITERATIONS = 200
IK_TOLERANCE_M = 1e-4  # m: a pose counts as reached within this much (and IK_TOLERANCE_RAD)
IK_TOLERANCE_RAD = 1e-3


def inverse_kinematics(
    model: mujoco.MjModel, scratch: mujoco.MjData, tcp_site: int, pose: np.ndarray, q_near: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """The arm's joint positions (6,) rad that put the TCP site at ``pose`` (6,) (m, rotation vector
    rad), found by damped least squares from ``q_near`` within the joint ranges, with the TCP
    Jacobian there ((6, 6), rows [v; w]); None where it does not converge (out of reach).
    Works on ``scratch`` (an MjData of ``model`` that nothing else uses), never on the simulation's."""
    target_quat, quats = np.zeros(4), np.zeros((2, 4))
    rotvec_to_quat(np.asarray(pose[3:], dtype=float), target_quat)
    site_jacobians = (np.zeros((3, model.nv)), np.zeros((3, model.nv)))
    jacobian, error = np.zeros((6, 6)), np.zeros(6)
    limited = model.jnt_limited[:6].astype(bool)
    low, high = model.jnt_range[:6, 0], model.jnt_range[:6, 1]
    scratch.qpos[:6] = q_near
    for _ in range(IK_ITERATIONS):
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_comPos(model, scratch)
        site_pose_error(error, pose[:3], target_quat, scratch, tcp_site, quats)
        arm_jacobian(model, scratch, tcp_site, site_jacobians, jacobian)
        if np.linalg.norm(error[:3]) < IK_TOLERANCE_M and np.linalg.norm(error[3:]) < IK_TOLERANCE_RAD:
            return scratch.qpos[:6].copy(), jacobian.copy()
        step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + IK_DAMPING**2 * np.eye(6), error)
        q = scratch.qpos[:6] + step
        scratch.qpos[:6] = np.where(limited, np.clip(q, low, high), q)
    return None


class ArmServo:
    """speedL / servoL on the model's arm through differential IK at the TCP site ``tcp_site``."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, tcp_site: int):
        arm_dof = [model.joint(n).dofadr[0] for n in scene.ARM_JOINTS]
        arm_qadr = [model.joint(n).qposadr[0] for n in scene.ARM_JOINTS]
        arm_act = [model.actuator(n.removesuffix("_joint")).id for n in scene.ARM_JOINTS]
        if not (arm_dof == arm_qadr == arm_act == list(range(6))):
            raise ValueError("the scene must list the arm's six joints and servos first, in order")
        self.model, self.data, self.tcp_site = model, data, tcp_site
        # s: the servos' damping over stiffness, turning joint rates into a position lead
        self._kv_over_kp = -model.actuator_biasprm[:6, 2] / model.actuator_gainprm[:6, 0]
        # Buffers: nothing is allocated per substep.
        self._site_jacobians = (np.zeros((3, model.nv)), np.zeros((3, model.nv)))  # arm_jacobian's
        self._jacobian = np.zeros((6, 6))  # TCP Jacobian of the arm's joints
        self._jjt = np.zeros((6, 6))  # J J^T + damping^2 I, then its Cholesky factor
        self._jjt_diagonal = self._jjt.reshape(-1)[::7]  # view of the diagonal
        self._ik_solution = np.zeros(6)  # (J J^T + damping^2 I)^-1 twist
        self.joint_targets = np.zeros(6)  # rad, servo targets
        self.joint_rates = np.zeros(6)  # rad/s, from the IK
        self.twist = np.zeros(6)  # [m/s; rad/s], TCP twist being executed (ramped)
        self.twist_target = np.zeros(6)  # speedL's commanded twist
        self._twist_step = np.zeros(6)  # this substep's change of the executed twist
        self.acceleration = STOP_DECELERATION  # m/s^2 (rad/s^2 for the rotation), speedL's ramp
        self.pose_mode = False  # servoL (pose target) instead of speedL (twist)
        self._pose_position = np.zeros(3)  # m, servoL target
        self._pose_quat = np.zeros(4)  # servoL target orientation
        self._pose_time_constant = 0.1  # s, servoL: lookahead_time + 1 / gain
        self._tcp_quat = np.zeros(4)
        self._quats = np.zeros((2, 4))  # site_pose_error's buffers
        self._tcp_rotvec = np.zeros(3)
        self._site_velocity = np.zeros(6)  # [w; v] as mj_objectVelocity returns it

    # --- commands ---------------------------------------------------------------------------------

    def command_twist(self, twist: np.ndarray, acceleration: float) -> None:
        """speedL: ramp the executed TCP twist (6,) [m/s; rad/s] to ``twist`` at ``acceleration``."""
        self.twist_target[:] = twist
        self.acceleration = acceleration
        self.pose_mode = False

    def command_pose(self, pose: np.ndarray, time_constant: float) -> None:
        """servoL: servo the TCP towards ``pose`` (6,) with the twist e / ``time_constant`` (s)."""
        self._pose_position[:] = pose[:3]
        rotvec_to_quat(pose[3:], self._pose_quat)
        self._pose_time_constant = time_constant
        self.pose_mode = True

    def stop(self) -> None:
        """speedStop: decelerate the TCP to rest at STOP_DECELERATION."""
        self.twist_target[:] = 0.0
        self.acceleration = STOP_DECELERATION
        self.pose_mode = False

    def hold(self) -> None:
        """Come to rest where the joints are now (servo targets = joint positions, no twist)."""
        self.joint_targets[:] = self.data.qpos[:6]
        self.joint_rates[:] = 0.0
        self.twist[:] = 0.0
        self.twist_target[:] = 0.0
        self.pose_mode = False
        self.data.ctrl[:6] = self.joint_targets

    # --- the TCP ----------------------------------------------------------------------------------

    def tcp_pose(self) -> np.ndarray:
        """(6,) the TCP's pose in the base frame: position m, rotation vector rad."""
        pose = np.empty(6)
        pose[:3] = self.data.site_xpos[self.tcp_site]
        mujoco.mju_mat2Quat(self._tcp_quat, self.data.site_xmat[self.tcp_site])
        mujoco.mju_quat2Vel(self._tcp_rotvec, self._tcp_quat, 1.0)
        pose[3:] = self._tcp_rotvec
        return pose

    def tcp_twist(self) -> np.ndarray:
        """(6,) the TCP's twist [v m/s; w rad/s], base frame."""
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.tcp_site, self._site_velocity, 0
        )
        twist = np.empty(6)
        twist[:3] = self._site_velocity[3:]
        twist[3:] = self._site_velocity[:3]
        return twist

    # --- one physics substep ----------------------------------------------------------------------

    def step(self, h: float) -> None:
        """Set the servo targets for one substep of ``h`` s: twist -> joint rates (DLS IK) -> targets."""
        if self.pose_mode:
            self._pose_error()
            self.twist *= 1.0 / self._pose_time_constant
        else:
            self._ramp_twist(h)
        arm_jacobian(self.model, self.data, self.tcp_site, self._site_jacobians, self._jacobian)
        mujoco.mju_mulMatMatT(self._jjt, self._jacobian, self._jacobian)
        self._jjt_diagonal += IK_DAMPING**2
        mujoco.mju_cholFactor(self._jjt, 0.0)
        mujoco.mju_cholSolve(self._ik_solution, self._jjt, self.twist)
        mujoco.mju_mulMatTVec(self.joint_rates, self._jacobian, self._ik_solution)
        fastest = float(np.abs(self.joint_rates).max()) / JOINT_SPEED_LIMIT
        if fastest > 1.0:
            self.joint_rates *= 1.0 / fastest
        mujoco.mju_addToScl(self.joint_targets, self.joint_rates, h)
        lead = self.joint_targets - self.data.qpos[:6]
        if float(np.abs(lead).max()) > FOLLOWING_ERROR_LIMIT:
            np.clip(lead, -FOLLOWING_ERROR_LIMIT, FOLLOWING_ERROR_LIMIT, out=lead)
            self.joint_targets[:] = self.data.qpos[:6] + lead
        ctrl = self.data.ctrl[:6]
        mujoco.mju_scl(ctrl, self.joint_rates, 1.0)
        ctrl *= self._kv_over_kp
        ctrl += self.joint_targets

    def _ramp_twist(self, h: float) -> None:
        """Move the executed twist towards the target by at most acceleration * h per part."""
        step = self.acceleration * h
        mujoco.mju_sub(self._twist_step, self.twist_target, self.twist)
        for part in (self._twist_step[:3], self._twist_step[3:]):
            norm = mujoco.mju_norm3(part)
            if norm > step:
                part *= step / norm
        self.twist += self._twist_step

    def _pose_error(self) -> None:
        """``twist`` = servo target minus TCP: position (m) and rotation vector of R_d R^T (rad)."""
        site_pose_error(
            self.twist, self._pose_position, self._pose_quat, self.data, self.tcp_site, self._quats
        )
