"""``ur_ff`` refuses a policy whose action space or recording controller does not match its own.

A policy carries its dataset's provenance in its checkpoint (:mod:`lerobot_ff.policy_provenance`):
the action space it outputs and how ``ur_ff`` recorded the demonstrations
(:func:`lerobot_ff.robots.ur_ff.recording.recording_settings`). :func:`check_policy_matches`
compares that with the robot's config and refuses (:class:`PolicyMismatchError`, naming both
sides) when

- the action space does not fit ``reference_mode``: spline control points sent to a pose reference,
  pose targets to a spline reference, any policy to ``stream`` (which executes a device's samples);
- the velocity feedforward differs: demonstrations recorded with feedforward rolled out
  position-only, or the reverse (the paper's ablation: the policy learned the other controller's
  dynamics);
- the action rate differs where it sets the time scale: a spline's knot spacing, or the finite
  difference period ``1 / action_fps`` of the velocity feedforward;

unless ``UrFfConfig.allow_mismatched_policy`` is set, the opt-in that exists to run that ablation.
Differences that do not change what the actions mean (interpolation, acceleration feedforward,
stiffness, mass) are returned for a warning. A policy without provenance (foreign data, or trained
without lerobot-ff) is not refused: the caller warns once.

:class:`PolicyGuard` applies the check in ``ur_ff.send_action`` to the newest policy of the process
(:func:`lerobot_ff.rendezvous.policy`), once per policy, before its first action moves the robot:
the stock ``lerobot-record --policy.path``, ``lerobot-rollout`` and ``lerobot-eval`` load the policy's
preprocessor, and LeRobot's async-inference client (``robot_client``) names the policy the server
runs, in the robot's process (:mod:`lerobot_ff.policy_provenance` hooks both), before it builds
the robot: a remote policy is checked at ``connect()`` already. A remote policy's
provenance is read from what the client names (a folder on this machine, a hub repo id through the
hub cache) or from ``UrFfConfig.policy_provenance``; where neither can be read the guard refuses and
says how to pass it. :func:`lerobot_ff.contracts.read_policy_provenance` is the one reader.
"""

from __future__ import annotations

import logging
import math
import weakref

from lerobot_ff import rendezvous
from lerobot_ff.contracts import (
    CHECKPOINT_PROVENANCE_FILE,
    PolicyProvenanceUnavailable,
    read_policy_provenance,
)

from .config_ur_ff import UrFfConfig
from .recording import action_space_of, recording_settings

logger = logging.getLogger(__name__)

OPT_IN = "--robot.allow_mismatched_policy=true"
PROVENANCE_OPTION = "--robot.policy_provenance"
RATE_TOLERANCE = 1e-6  # relative: a knot spacing of 1/30 s written as 0.0333... is the same rate
WARNED_SETTINGS = (
    "interpolation",
    "acceleration_feedforward",
    "stiffness_translation",
    "stiffness_rotation",
    "mass_translation",
    "mass_rotation",
)


class PolicyMismatchError(ValueError):
    """A policy whose action space or recording controller does not match the robot's."""


def _feedforward(velocity_feedforward: bool) -> str:
    return "with velocity feedforward" if velocity_feedforward else "position-only (no velocity feedforward)"


def _policy_action_space(provenance: dict) -> str | None:
    """The action space a policy outputs, from its provenance (None: unknown)."""
    if "action_space" in provenance:
        return provenance["action_space"]
    recording = provenance.get("recording")
    if recording is None:
        return None
    return "bspline" if recording.get("reference_mode") == "spline" else "pose"


def _policy_action_period_s(provenance: dict, action_space: str | None) -> float | None:
    """The time between the policy's actions (s): a spline's knot spacing, else the recording's period."""
    if action_space == "bspline" and provenance.get("knot_spacing_s"):
        return float(provenance["knot_spacing_s"])
    fps = (provenance.get("recording") or {}).get("action_fps")
    return 1.0 / float(fps) if fps else None


def policy_mismatches(config: UrFfConfig, provenance: dict) -> tuple[list[str], list[str]]:
    """``(refused, noted)``: the differences between a policy's ``provenance`` and the robot's
    ``config`` that the guard refuses, and those it only reports."""
    robot = recording_settings(config)
    refused, noted = [], []
    policy_space = _policy_action_space(provenance)
    robot_space = action_space_of(config.reference_mode)
    if policy_space is None:
        noted.append("the policy's action space is unknown")
    elif robot_space is None:
        refused.append(
            f"the policy outputs {policy_space} actions, but reference_mode 'stream' executes a "
            "teleoperator's samples, not a policy's actions"
        )
    elif policy_space != robot_space:
        refused.append(
            f"the policy outputs {policy_space} actions "
            f"({'spline control points' if policy_space == 'bspline' else 'pose targets'}), but "
            f"reference_mode {config.reference_mode!r} takes {robot_space} actions"
        )
    recording = provenance.get("recording")
    if recording is None:
        noted.append("the controller that recorded the policy's demonstrations is unknown")
    else:
        recorded_by = (
            f"its demonstrations were recorded {_feedforward(recording.get('velocity_feedforward'))}"
        )
        if bool(recording.get("velocity_feedforward")) != robot["velocity_feedforward"]:
            refused.append(
                f"{recorded_by} (reference_mode {recording.get('reference_mode')!r}), but this robot runs "
                f"{_feedforward(robot['velocity_feedforward'])} (reference_mode {config.reference_mode!r})"
            )
        for (
            key
        ) in WARNED_SETTINGS:  # None: not a setting of that mode (interpolation outside finite_difference)
            if recording.get(key) is not None and robot[key] is not None and recording[key] != robot[key]:
                noted.append(f"{key}: recorded with {recording[key]!r}, this robot has {robot[key]!r}")
        if recording.get("other_settings"):
            noted.append(
                f"episodes {sorted(recording['other_settings'], key=int)} of its dataset were recorded "
                "with other controller settings than the rest"
            )
    period = _policy_action_period_s(provenance, policy_space)
    robot_period = 1.0 / config.action_fps
    timed = config.reference_mode in ("finite_difference", "spline")
    if timed and period is not None and not math.isclose(period, robot_period, rel_tol=RATE_TOLERANCE):
        refused.append(
            f"the policy's actions are {period:.6g} s apart ({1.0 / period:.6g} Hz), but this robot's "
            f"action_fps {config.action_fps:g} Hz makes them {robot_period:.6g} s apart"
        )
    return refused, noted


def check_policy_matches(config: UrFfConfig, provenance: dict | None) -> list[str]:
    """Refuse a policy (its checkpoint's ``provenance``; None: unknown) that ``config`` must not run.

    Returns:
        What differs but is not refused (every difference when ``config.allow_mismatched_policy``),
        for the caller to warn about; for ``provenance`` None, one line saying it is unknown.

    Raises:
        PolicyMismatchError: naming the policy's side and the robot's of each refused difference,
            and the opt-in flag.
    """
    if provenance is None:
        return [
            "the policy carries no lerobot-ff provenance (foreign data, or trained without lerobot-ff): "
            "its action space and recording controller cannot be checked against this robot's"
        ]
    refused, noted = policy_mismatches(config, provenance)
    if not refused:
        return noted
    if config.allow_mismatched_policy:
        return [
            f"running a mismatched policy (allow_mismatched_policy): {reason}" for reason in refused
        ] + noted
    dataset = provenance.get("dataset") or {}
    source = f" (trained on {dataset['repo_id']})" if dataset.get("repo_id") else ""
    raise PolicyMismatchError(
        f"ur_ff refuses to execute this policy{source}:\n  - "
        + "\n  - ".join(refused)
        + f"\nRoll it out with the controller it was trained for, or pass {OPT_IN} to run it anyway "
        "(the paper's ablation)."
    )


def unreadable_policy(config: UrFfConfig, policy: rendezvous.LoadedPolicy, reason: str) -> list[str]:
    """A policy whose provenance cannot be read here: refused, unless ``allow_mismatched_policy``.

    Returns:
        The warning to log under the opt-in.

    Raises:
        PolicyMismatchError: naming the policy, why, how to pass the provenance and the opt-in flag.
    """
    if config.allow_mismatched_policy:
        return [f"running a policy whose provenance is unreadable (allow_mismatched_policy): {reason}"]
    if policy.remote:
        where = "on the policy server"
        fix = (
            f"Copy the checkpoint's {CHECKPOINT_PROVENANCE_FILE} (in its pretrained_model folder) to this "
            f"machine and pass {PROVENANCE_OPTION}=<that file>, or the checkpoint folder, or its hub "
            "repo id"
        )
    else:
        where = "loaded in this process"
        fix = f"Repair the checkpoint's {CHECKPOINT_PROVENANCE_FILE} (or delete it: the policy then runs unchecked)"
    raise PolicyMismatchError(
        f"ur_ff refuses to execute the policy {policy.source!r} ({where}): its provenance, the "
        f"controller it was trained for, cannot be read on this machine: {reason}\n"
        f"{fix}; or pass {OPT_IN} to run it unchecked."
    )


class PolicyGuard:
    """Checks the newest policy of this process against one robot's config, once per policy."""

    def __init__(self, config: UrFfConfig):
        self.config = config
        self._checked: weakref.ref | None = None  # the LoadedPolicy last checked (and passed)

    def check_remote(self) -> None:
        """At ``connect()``: the async-inference client names its remote policy before it builds the
        robot, so a refused one is refused before the robot starts (and before the server loads it)."""
        policy = rendezvous.policy()
        if policy is not None and policy.remote:
            self.check()

    def check(self) -> None:
        """Raise :class:`PolicyMismatchError` if the policy must not run here; warn about the rest."""
        policy = rendezvous.policy()
        if policy is None or (self._checked is not None and self._checked() is policy):
            return
        provenance, unavailable = policy.provenance, policy.unavailable
        if policy.remote and self.config.policy_provenance:  # what the user says the server runs
            try:
                provenance, unavailable = read_policy_provenance(self.config.policy_provenance), None
            except (PolicyProvenanceUnavailable, ValueError) as exc:
                unavailable = f"policy_provenance={self.config.policy_provenance!r}: {exc}"
        if unavailable is not None:
            notes = unreadable_policy(self.config, policy, unavailable)
        else:
            notes = check_policy_matches(self.config, provenance)
        self._checked = weakref.ref(policy)
        for note in notes:
            logger.warning("ur_ff policy guard: %s", note)
