"""The simulated wrist force/torque sensor: the wrench a UR reports, and the task's contact force.

MuJoCo's force/torque sensors report, in the site frame, what the flange exerts on the tool (the
sensor site's body and everything below it). At rest that balances the tool's weight and the
environment's push, so the push is minus the reading minus the weight. The caller holds the
driver's lock around every method.
"""

from __future__ import annotations

import numpy as np

from lerobot_ff.sim.headless import mujoco

GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2, must match the model's option/gravity (the driver checks)


class WristSensor:
    """The F/T sensor at the model's ``ft_sensor`` site, above the tool body ``tool``."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, tcp_site: int):
        self.model, self.data, self.tcp_site = model, data, tcp_site
        self._site = model.site("ft_sensor").id
        self._force_adr = model.sensor("ft_force").adr[0]
        self._torque_adr = model.sensor("ft_torque").adr[0]
        self._tool_body = model.body("tool").id
        self._tool_weight = model.body_subtreemass[self._tool_body] * GRAVITY  # N
        self._tool_bodies = [b for b in range(model.nbody) if self._below(b, self._tool_body)]
        self.bias = np.zeros(6)  # zeroFtSensor's offset
        self._lever = np.zeros(3)  # m
        self._moment = np.zeros(3)  # N m
        self._contact = np.zeros(3)  # N
        self._body_acceleration = np.zeros(6)  # [alpha; a] as mj_objectAcceleration returns it

    def reading(self) -> np.ndarray:
        """(6,) what the sensor reports: :meth:`wrench` minus the zeroing bias."""
        wrench = self.wrench()
        wrench -= self.bias
        return wrench

    def zero(self) -> None:
        """zeroFtSensor: the current wrench becomes the sensor's zero."""
        self.bias[:] = self.wrench()

    def wrench(self) -> np.ndarray:
        """(6,) [N; N m] the environment applies to the tool, base frame, torque about the TCP."""
        d = self.data
        wrench = np.empty(6)
        site_mat = d.site_xmat[self._site]
        site_pos = d.site_xpos[self._site]
        force, torque = wrench[:3], wrench[3:]
        mujoco.mju_mulMatVec3(force, site_mat, d.sensordata[self._force_adr : self._force_adr + 3])
        mujoco.mju_mulMatVec3(torque, site_mat, d.sensordata[self._torque_adr : self._torque_adr + 3])
        force += self._tool_weight
        force *= -1.0
        mujoco.mju_sub3(self._lever, d.subtree_com[self._tool_body], site_pos)
        mujoco.mju_cross(self._moment, self._lever, self._tool_weight)
        torque += self._moment
        torque *= -1.0  # environment's torque about the site
        mujoco.mju_sub3(self._lever, site_pos, d.site_xpos[self.tcp_site])
        mujoco.mju_cross(self._moment, self._lever, force)
        torque += self._moment  # ... about the TCP
        return wrench

    def contact_force(self) -> float:
        """N: magnitude of the force the environment applies to the tool, from the reading with the
        tool's own weight *and inertia* removed (sum over its bodies of m (a - g), which MuJoCo's
        accelerations give exactly): what the fixture, through the held cube, pushes. The driver's
        wrench keeps the inertia in, as a real sensor does."""
        d, contact = self.data, self._contact
        mujoco.mju_mulMatVec3(
            contact, d.site_xmat[self._site], d.sensordata[self._force_adr : self._force_adr + 3]
        )
        contact *= -1.0
        for body in self._tool_bodies:
            mujoco.mj_objectAcceleration(
                self.model, d, mujoco.mjtObj.mjOBJ_BODY, body, self._body_acceleration, 0
            )
            mujoco.mju_addToScl3(contact, self._body_acceleration[3:], self.model.body_mass[body])
        return mujoco.mju_norm3(contact)

    def _below(self, body: int, root: int) -> bool:
        """Whether ``body`` is ``root`` or in its subtree."""
        while body > 0:
            if body == root:
                return True
            body = self.model.body_parentid[body]
        return False
