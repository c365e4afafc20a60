"""The contracts every layer shares: action/observation keys, what a valid number and pose are, the
files lerobot-ff writes beside a dataset and a checkpoint (docs/ARCHITECTURE.md) and the LeRobot release whose
internals it wraps. The bottom layer: it imports nothing of lerobot_ff or LeRobot (torch tensors
are recognised without importing torch)."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path

import numpy as np

# --- action and observation keys ------------------------------------------------------------------

POSE_KEYS: tuple[str, ...] = ("x.pos", "y.pos", "z.pos", "rx.pos", "ry.pos", "rz.pos")
"""TCP pose in the robot base frame: position (m) and rotation vector (rad)."""

VELOCITY_KEYS: tuple[str, ...] = ("x.vel", "y.vel", "z.vel", "rx.vel", "ry.vel", "rz.vel")
"""Twist: linear velocity (m/s) and base-frame angular velocity (rad/s)."""

ACCELERATION_KEYS: tuple[str, ...] = ("x.acc", "y.acc", "z.acc", "rx.acc", "ry.acc", "rz.acc")
"""Linear (m/s²) and base-frame angular (rad/s²) acceleration."""

GRIPPER_KEY = "gripper.pos"
"""Gripper command in [0, 1] (0 open, 1 closed); never gets feedforward."""

ACTION_KEYS: tuple[str, ...] = (*POSE_KEYS, GRIPPER_KEY)
"""Default layout of a flat action tensor."""

ENVIRONMENT_STATE_KEYS: tuple[str, ...] = ("cube.x", "cube.y", "cube.z", "cube.rx", "cube.ry", "cube.rz")
"""Simulation only (``ur_ff`` with ``sim_environment_state``): the cube's pose in the base frame,
centre (m) and rotation vector (rad); a dataset stores them as ``observation.environment_state``."""

HOLE_FRAME_STATE_KEYS: tuple[str, ...] = (
    "cube_in_hole.x",
    "cube_in_hole.y",
    "cube_in_hole.z",
    "cube_in_hole.rx",
    "cube_in_hole.ry",
    "cube_in_hole.rz",
)
"""Simulation only (``sim_environment_frame="hole"``): the cube's pose in the hole's frame (origin on
the hole axis at the plate's top surface, the fixture's axes), centre (m) and rotation vector (rad)."""

WRENCH_KEYS: tuple[str, ...] = ("fx.N", "fy.N", "fz.N", "tx.Nm", "ty.Nm", "tz.Nm")
"""``ur_ff`` with ``observe_wrench``: the conditioned wrench the admittance law got on the tick of the
observed pose, base frame, the force (N) and torque (N m) the environment applies to the tool."""

REFERENCE_KEYS: tuple[str, ...] = ("x_d.pos", "y_d.pos", "z_d.pos", "rx_d.pos", "ry_d.pos", "rz_d.pos")
"""``ur_ff`` with ``observe_reference``: the reference pose ``x_d`` the controller tracked on the tick
of the observed pose, base frame, position (m) and rotation vector (rad)."""

ENVIRONMENT_STATE_FEATURE = "observation.environment_state"
"""LeRobot's feature name of privileged, non-robot state (what ACT and diffusion accept instead of images)."""

# --- the control-rate telemetry log ---------------------------------------------------------------

TELEMETRY_DIR = "meta/ff_telemetry"
"""Where a recorded dataset keeps its episodes' control-rate logs, relative to the dataset root."""

TELEMETRY_VECTOR_FIELDS: tuple[str, ...] = ("x_d", "xd_d", "xdd_d", "x", "xd", "wrench", "command")
"""The ``(N, 6)`` arrays of a log: reference pose, twist, acceleration; measured pose, twist; wrench;
commanded twist. Beside them: ``t`` (N,) s, ``limit_flags`` (N,) int, ``gripper_d`` (N,)."""

FRAME_ACTION_KEY = "action"
FRAME_STATE_KEY = "observation.state"
TELEMETRY_FRAME_FIELDS: tuple[str, ...] = ("frame_t", "frame_action", "frame_state")
"""What identifies the episode a dataset-delimited log belongs to, one row per frame the dataset
took: ``frame_t`` (F,) s since the first frame, the driver time of the frame's observation;
``frame_action`` (F, D) float32, the frame's ``action`` as the dataset stores it; ``frame_state``
(F, S) float32, its ``observation.state`` (absent if a frame had none). A script's episode has none."""


def telemetry_file_name(episode_index: int) -> str:
    """``episode_XXXXXX.npz``: the log of one episode."""
    return f"episode_{episode_index:06d}.npz"


def telemetry_path(root: str | Path, episode_index: int) -> Path:
    """``<root>/meta/ff_telemetry/episode_XXXXXX.npz`` of one episode."""
    return Path(root) / TELEMETRY_DIR / telemetry_file_name(episode_index)


# --- provenance -----------------------------------------------------------------------------------

PROVENANCE_PATH = "meta/lerobot_ff.json"
"""A dataset's provenance sidecar, relative to the dataset root: how ``ur_ff`` recorded it
(``recording``) and, once converted, its action space (docs/ARCHITECTURE.md, *Provenance*)."""


def read_provenance_file(root: str | Path) -> dict | None:
    """The sidecar of the dataset at ``root`` as a dict, or None where there is none.

    Raises:
        ValueError: the sidecar is not a JSON object (named, with the parser's reason).
    """
    path = Path(root) / PROVENANCE_PATH
    return _read_json_object(path) if path.is_file() else None


def _read_json_object(path: Path) -> dict:
    try:
        provenance = json.loads(Path(path).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path} is not valid JSON: {exc}") from exc
    if not isinstance(provenance, dict):
        raise ValueError(f"{path} must hold a JSON object, got {type(provenance).__name__}")
    return provenance


def write_provenance_file(root: str | Path, provenance: Mapping, relative: str = PROVENANCE_PATH) -> Path:
    """Write ``provenance`` as the sidecar of the dataset at ``root`` (whole, or not at all); with
    ``relative=CHECKPOINT_PROVENANCE_FILE``, that of the checkpoint folder ``root``."""
    path = Path(root) / relative
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(json.dumps(provenance, indent=2) + "\n")
    partial.replace(path)
    return path


CHECKPOINT_PROVENANCE_FILE = "lerobot_ff.json"
"""A policy checkpoint's provenance, beside its ``config.json`` in the ``pretrained_model`` folder
(or at the root of its hub repo): the training dataset's sidecar without its episode bookkeeping,
plus ``dataset``. Stock LeRobot loads the folder without reading it (docs/ARCHITECTURE.md)."""

LEGACY_PROVENANCE_STEP = "ff_policy_provenance"
"""The processor step older checkpoints carry their provenance in (``policy_preprocessor.json``)."""

POLICY_PREPROCESSOR_FILE = "policy_preprocessor.json"  # LeRobot's POLICY_PREPROCESSOR_DEFAULT_NAME + .json


class PolicyProvenanceUnavailable(FileNotFoundError):
    """A policy's checkpoint, and so its provenance, cannot be read on this machine."""


def read_policy_provenance(
    source: str | Path, *, revision: str | None = None, cache_dir: str | Path | None = None
) -> dict | None:
    """The provenance of the policy at ``source``; None when it carries none (trained without
    lerobot-ff, or on a dataset without a sidecar).

    ``source`` is a checkpoint's ``pretrained_model`` folder, its :data:`CHECKPOINT_PROVENANCE_FILE`
    itself, or a hub repo id (read through the hub cache, which ``HF_HUB_OFFLINE`` confines it to). A
    checkpoint without the file is read from the :data:`LEGACY_PROVENANCE_STEP` of its preprocessor.

    Raises:
        PolicyProvenanceUnavailable: no such folder or file here, the repo (or, offline, the files)
            not in the hub cache, or a folder that is not a policy checkpoint.
        ValueError: the provenance file or the preprocessor config is not a JSON object.
    """
    path = Path(source)
    if path.is_file():
        return _read_json_object(path)
    if path.is_dir():
        if (path / CHECKPOINT_PROVENANCE_FILE).is_file():
            return _read_json_object(path / CHECKPOINT_PROVENANCE_FILE)
        if not (path / POLICY_PREPROCESSOR_FILE).is_file():
            raise PolicyProvenanceUnavailable(
                f"{path} holds neither {CHECKPOINT_PROVENANCE_FILE} nor {POLICY_PREPROCESSOR_FILE}: "
                "not a LeRobot policy checkpoint folder"
            )
        return _legacy_step_provenance(path / POLICY_PREPROCESSOR_FILE)
    return _read_hub_provenance(str(source), revision, cache_dir)


def _legacy_step_provenance(preprocessor_file: Path) -> dict | None:
    for step in _read_json_object(preprocessor_file).get("steps", []):
        if step.get("registry_name") == LEGACY_PROVENANCE_STEP:
            return step.get("config", {}).get("provenance")
    return None


def _read_hub_provenance(repo_id: str, revision: str | None, cache_dir) -> dict | None:
    # huggingface_hub (23 ms to import) only for a hub repo id: the math layers import contracts.
    from huggingface_hub import hf_hub_download
    from huggingface_hub.errors import EntryNotFoundError, HFValidationError, LocalEntryNotFoundError

    def fetch(filename: str) -> Path | None | PolicyProvenanceUnavailable:
        """The file's local path; None: the repo has no such file; the error: it cannot be told."""
        try:
            return Path(hf_hub_download(repo_id, filename, revision=revision, cache_dir=cache_dir))
        except HFValidationError as exc:
            return PolicyProvenanceUnavailable(
                f"{repo_id} is no folder or file on this machine, nor a hub repo id ({exc})"
            )
        # Not in the cache, and the hub offline (HF_HUB_OFFLINE) or unreachable.
        except LocalEntryNotFoundError as exc:
            return PolicyProvenanceUnavailable(
                f"{filename} of {repo_id} is not in the hub cache and the hub is offline or "
                f"unreachable ({exc})"
            )
        except EntryNotFoundError:  # the repo exists and has no such file
            return None
        except Exception as exc:  # no such repo, no access (httpx's errors are not all OSError)
            return PolicyProvenanceUnavailable(f"{filename} of {repo_id} cannot be read: {exc!r}")

    sidecar = fetch(CHECKPOINT_PROVENANCE_FILE)
    if isinstance(sidecar, Path):
        return _read_json_object(sidecar)
    preprocessor = fetch(POLICY_PREPROCESSOR_FILE)
    legacy = _legacy_step_provenance(preprocessor) if isinstance(preprocessor, Path) else None
    if legacy is not None:
        return legacy  # an old checkpoint's step (it never has the file)
    if sidecar is None and not isinstance(preprocessor, PolicyProvenanceUnavailable):
        return None  # the repo has neither: a policy trained without lerobot-ff
    raise sidecar if isinstance(sidecar, PolicyProvenanceUnavailable) else preprocessor


# --- the LeRobot release ----------------------------------------------------------------------------

LEROBOT_VERSION = "0.6.1"
"""The LeRobot release lerobot-ff is built on (pinned in pyproject.toml). What wraps LeRobot's
internals checks it (:func:`require_lerobot_version`) and pins the wrapped signatures in a test."""


def require_lerobot_version(what: str) -> None:
    """RuntimeError naming ``what`` unless the installed LeRobot is :data:`LEROBOT_VERSION`."""
    installed = metadata.version("lerobot")
    if installed != LEROBOT_VERSION:
        raise RuntimeError(
            f"lerobot-ff {what} wraps internals of LeRobot {LEROBOT_VERSION}, and LeRobot {installed} is "
            f"installed: install lerobot=={LEROBOT_VERSION} (pyproject.toml pins it), or port the wrapper "
            "and its pinned signatures (tests) to the new release"
        )


# --- numbers and poses at every boundary ------------------------------------------------------------

MAX_ROTVEC_NORM = 100.0
"""rad: the longest rotation vector accepted (UR reports |r| <= pi; unwrapped curves may pass pi)."""

_REAL_DTYPE_KINDS = "iuf"  # numpy dtype kinds of real numbers: signed, unsigned integers and floats


def _describe(value) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:37] + '...'}"


def _torch_tensor_type():
    torch = sys.modules.get("torch")  # a tensor exists only if torch is loaded: never import it here
    return None if torch is None else torch.Tensor


def _real_tensor(value) -> bool:
    return not value.dtype.is_complex and str(value.dtype) != "torch.bool"


def real_number(value, name: str) -> float:
    """``value`` as a finite float; ``ValueError`` naming ``name`` and the value's type otherwise.

    A real number is a Python ``int`` or ``float`` (not ``bool``), a numpy integer or floating
    scalar, or a numpy array or torch tensor holding exactly one element of an integer or floating
    dtype (0-d or 1-element). Strings and bytes (numeric or not), ``bool``, complex numbers,
    ``None``, sequences, fractions and decimals are refused, as are NaN, +-inf and integers too
    large for a float (``10**400``).
    """
    kind = type(value)
    if kind is float or kind is int:  # the common case first
        number = value
    elif isinstance(value, bool | np.bool_ | str | bytes):
        raise ValueError(f"{name} must be a real number, got {_describe(value)}")
    elif isinstance(value, int | float | np.integer | np.floating):
        number = value
    elif isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in _REAL_DTYPE_KINDS:
        number = value.item()
    elif (tensor := _torch_tensor_type()) is not None and isinstance(value, tensor):
        if value.numel() != 1 or not _real_tensor(value):
            raise ValueError(
                f"{name} must be a real number, got a tensor of shape {tuple(value.shape)} and dtype {value.dtype} "
                "(Tensor; one element of an integer or floating dtype is accepted)"
            )
        number = value.item()
    else:
        raise ValueError(
            f"{name} must be a real number (int, float, numpy real scalar, or a one-element array or "
            f"tensor of a real dtype), got {_describe(value)}"
        )
    try:
        number = float(number)
    except OverflowError:
        raise ValueError(f"{name} is an int of {len(str(value))} digits; it must fit a float") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} is {number}; it must be finite")
    return number


def check_pose(value, name: str = "pose") -> np.ndarray:
    """A new ``(6,)`` float64 array of the pose ``[x, y, z, rx, ry, rz]`` (m, rotation vector rad).

    ``value`` is a numpy array or torch tensor of a real dtype and shape ``(6,)``, or a list or tuple
    of six :func:`real_number` values; every entry finite and ``|r| <= MAX_ROTVEC_NORM``.
    ``ValueError`` naming ``name`` and what is wrong otherwise. The one pose validator: actions,
    stream samples, references and teleoperators all call it.
    """
    tensor = _torch_tensor_type()
    if isinstance(value, list | tuple):
        if len(value) != 6:
            raise ValueError(f"{name} must be 6 numbers [x, y, z, rx, ry, rz] (m, rad), got {len(value)}")
        pose = np.array([real_number(v, f"{name}[{i}]") for i, v in enumerate(value)])
    elif isinstance(value, np.ndarray) and value.dtype.kind in _REAL_DTYPE_KINDS:
        pose = value.astype(np.float64)
    elif tensor is not None and isinstance(value, tensor) and _real_tensor(value):
        pose = value.detach().cpu().numpy().astype(np.float64)
    else:
        raise ValueError(
            f"{name} must be 6 real numbers [x, y, z, rx, ry, rz] (m, rad) as an array, tensor, list or "
            f"tuple, got {_describe(value)}"
        )
    if pose.shape != (6,):
        raise ValueError(f"{name} must have shape (6,) [x, y, z, rx, ry, rz] (m, rad), got {pose.shape}")
    values = pose.tolist()
    if not all(map(math.isfinite, values)):
        raise ValueError(f"{name} must be finite, got {values}")
    rotation = math.hypot(*values[3:])
    if rotation > MAX_ROTVEC_NORM:
        raise ValueError(
            f"{name}: the rotation vector {values[3:]} has norm {rotation:.3g} rad; expected at most "
            f"{MAX_ROTVEC_NORM:g} rad (axis * angle)"
        )
    return pose


def pose_from_keys(mapping: Mapping, name: str) -> np.ndarray:
    """The pose ``(6,)`` under :data:`POSE_KEYS` of ``mapping`` (:func:`real_number` per key, then
    :func:`check_pose`); ``ValueError`` naming the missing keys or the bad entry."""
    missing = [key for key in POSE_KEYS if key not in mapping]
    if missing:
        raise ValueError(f"{name} is missing {missing}; expected all of {list(POSE_KEYS)}")
    return check_pose([real_number(mapping[key], f"{name}[{key!r}]") for key in POSE_KEYS], name)
