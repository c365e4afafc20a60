"""lerobot-train on several processes: `accelerate launch` of the tiny ACT on two CPU processes.

``--multi_gpu`` is accelerate's name for "start one process per --num_processes with torchrun";
with ``--policy.device=cpu`` lerobot-train builds ``Accelerator(cpu=True)``, which joins the ranks
over gloo (DistributedType.MULTI_CPU). Each rank trains on its own part of every batch
(effective batch = per-process batch x processes) and rank 0 writes the checkpoint.
"""

from __future__ import annotations

import json
import socket

import numpy as np
import pytest

from tests.helpers.cli import BIN, CONFIGS, run_cli
from tests.helpers.sim_dataset import CAMERA_SIZE
from tests.helpers.tiny_act_cli import TINY_ACT

pytestmark = pytest.mark.slow
PROCESSES = 2
STEPS = 3


def free_port() -> int:
    with socket.socket() as probe:  # another test (or engineer) may hold accelerate's default 29500
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_two_cpu_processes_train_act_to_a_loadable_checkpoint(sim_dataset, tmp_path):
    import torch
    from lerobot.policies.act.modeling_act import ACTPolicy

    output_dir = tmp_path / "train"
    output = run_cli(
        "accelerate",
        "launch",
        "--multi_gpu",
        f"--num_processes={PROCESSES}",
        "--num_machines=1",
        "--mixed_precision=no",
        "--dynamo_backend=no",
        f"--main_process_port={free_port()}",
        str(BIN / "lerobot-train"),
        f"--config_path={CONFIGS / 'sim_train_act.yaml'}",
        f"--dataset.repo_id={sim_dataset.repo_id}",
        f"--dataset.root={sim_dataset.root}",
        f"--output_dir={output_dir}",
        f"--steps={STEPS}",
        f"--save_freq={STEPS}",
        *TINY_ACT,
        cwd=tmp_path,
        timeout_s=600,
    )
    assert f"Effective batch size: 2 x {PROCESSES} = {2 * PROCESSES}" in output
    checkpoint = output_dir / "checkpoints" / "last"
    state = json.loads((checkpoint / "training_state" / "training_step.json").read_text())
    assert state == {"step": STEPS, "num_processes": PROCESSES, "batch_size": 2}
    assert f"step:{STEPS} " in output

    policy = ACTPolicy.from_pretrained(checkpoint / "pretrained_model")
    policy.eval()
    assert all(torch.isfinite(p).all() for p in policy.parameters())
    width, height = CAMERA_SIZE
    observation = {
        "observation.state": torch.zeros(1, 7),
        "observation.images.front": torch.rand(1, 3, height, width),
    }
    with torch.no_grad():
        action = policy.select_action(observation)
    assert tuple(action.shape) == (1, 7) and np.isfinite(action.numpy()).all()
