"""Run the installed console scripts (lerobot-record, lerobot-train, ...) as a user does."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent  # the virtual environment's console scripts
REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs" / "lerobot"
# Lines of LeRobot's torchcodec fallback warning (a traceback per FFmpeg version), not worth a report.
NOISE = ("Traceback", "OSError", "File ", "The above exception", "FFmpeg version", "raise ", "ctypes", "^")


def run_cli(
    name: str,
    *args: str,
    cwd: Path,
    timeout_s: float = 300.0,
    fails: bool = False,
    tiny_pi05_hub: Path | None = None,
    python_module: bool = False,
) -> str:
    """Run console script ``name`` with ``args`` in ``cwd`` offline and headless; returns its output
    (stdout and stderr). A non-zero exit fails the test with the end of that output (``fails``: a
    zero exit does, the command must refuse).

    With ``tiny_pi05_hub`` (the hub cache of tests/helpers/tiny_pi05.py) the script runs through
    ``python -m tests.helpers.tiny_pi05``: the stock entry point with the tiny π0.5 sizes in place
    and the stand-in tokenizer found in that cache. ``python_module``: ``name`` is a module run as
    ``python -m name`` (LeRobot's async-inference client and server have no console script)."""
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "MUJOCO_GL": "egl",
        "WANDB_MODE": "disabled",
        "HF_LEROBOT_HOME": str(cwd / "hf_lerobot_home"),
    }
    command = [sys.executable, "-m", name] if python_module else [str(BIN / name)]
    if tiny_pi05_hub is not None:
        env["HF_HUB_CACHE"] = str(tiny_pi05_hub)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
        command = [sys.executable, "-m", "tests.helpers.tiny_pi05", name]
    proc = subprocess.run(
        [*command, *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout_s,
    )
    if fails:
        assert proc.returncode != 0, f"{name} {' '.join(args)}\nexited with 0, expected a refusal"
    elif proc.returncode != 0:
        lines = [line for line in proc.stdout.splitlines() if not line.lstrip().startswith(NOISE)]
        tail = "\n".join(lines[-60:])
        raise AssertionError(f"{name} {' '.join(args)}\nexited with {proc.returncode}:\n{tail}")
    return proc.stdout
