"""The paper's policy study (its Table II and cumulative-success figure) in simulation, one command.

    python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study
    python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study_quick

Stages, each with a progress bar; the first two are cached under ``cache_dir`` by a hash of the
settings that define them (a re-run with the same settings skips them):

1. **Demonstrations** (:mod:`lerobot_ff.experiments.policy_demos`): the scripted operator through
   LeRobot's ``record()``, the same scene seeds (screened: the operator succeeds with both
   controllers) recorded twice, with the position-only controller (the baseline's data) and with
   finite-difference velocity feedforward (the paper's "finite difference" teleoperation), each
   with its 500 Hz telemetry, ``ur_ff`` on lock-step MuJoCo with ``sim_environment_state``. The
   cube's pose is split into ``observation.environment_state``
   (:func:`~lerobot_ff.datasets.environment_state.split_environment_state`); the feedforward
   dataset is converted to the spline action space (``lerobot-ff convert``'s
   :func:`~lerobot_ff.datasets.convert.convert_dataset`). The two recordings run in parallel
   processes (``record()`` paces itself by the wall clock, so each is real time).
2. **Training**: stock ``lerobot-train``, one run per dataset (position, feedforward, spline), the
   same policy type, hyperparameters and seed; by default through ``python -m lerobot_ff.training``
   (its frames served from memory, the same weights; ``train_reader="stock"``:
   ``python -m lerobot.scripts.lerobot_train`` itself).
3. **Rollouts** in lock-step simulation: the checkpoint loaded by LeRobot's ``make_policy``, its
   saved pre/post-processors, ``predict_action`` (``select_action``) each frame, the
   observation built by ``build_dataset_frame`` from the training dataset's features. One list of
   scene seeds (disjoint from the demonstrations') for every row, ``timeout_s`` cutoff. Rows
   (:data:`~.config.ROWS`): baseline, finite difference, spline (velocity FF), spline (velocity +
   acceleration FF) and the ablation (the feedforward-trained policy rolled out position-only).

Per trial (units in the names): ``success``, ``completion_time_s``, ``insertion_force_peak_n``,
``transfer_rms_error_m`` and the reference's velocity jumps at chunk seams
(``seam_velocity_jump_mean_mps``, beside ``interior_velocity_jump_mean_mps`` at the other frames).
With a policy there is no operator phase: the *transfer phase* of a rollout is the frames during
which the cube is lifted (its centre more than ``LIFT_M`` above where it lay at the reset) and
not yet in the hole region (the task monitor's ``cube_in_hole_region``), the error of a control
tick |x_d - x| (TCP position, m). The velocity jump at frame k is |xd_d(after) - xd_d(before)|
(linear, m/s) across the first control tick of frame k's action; seams are the frames where the
policy starts a new chunk (every ``n_action_steps`` frames, frame 0 excluded).

The results file (:mod:`lerobot_ff.experiments.results` layout) holds one record per trial with
``controller`` = the row; the ablation's records carry ``welch_alternative: "greater"`` so that
:func:`~lerobot_ff.experiments.stats.summarise` tests it for an increase. ``table_ii.md`` puts
the paper's Table II beside ours; ``lerobot-ff report results.json`` redraws table and plots.

One module per stage: :mod:`.config` (the config, the rows, the stage cache), :mod:`.demonstrations`,
:mod:`.training`, :mod:`.rollout`, :mod:`.table` (Table II and the report, all that ``lerobot-ff
report`` imports) and :mod:`.app` (:func:`~.app.run_study` and the Hydra app).
"""

from __future__ import annotations

# The stages load on first use: `lerobot-ff report` imports the table module alone, and
# `python -m lerobot_ff.experiments.policy_study` runs the app module fresh.
_PUBLIC = {
    "PolicyStudyConfig": "config",
    "ROWS": "config",
    "run_study": "app",
    "summarise_study": "table",
    "table_ii": "table",
}
__all__ = tuple(_PUBLIC)


def __getattr__(name: str):
    if name in _PUBLIC:
        from importlib import import_module

        return getattr(import_module(f"{__name__}.{_PUBLIC[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
