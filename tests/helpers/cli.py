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


class StartedCli:
    """A console script started by :func:`start_cli`; :meth:`output` waits for it and checks its exit."""

    def __init__(
        self, name: str, args: tuple[str, ...], process: subprocess.Popen, fails: bool, timeout_s: float
    ):
        self.name, self.args, self.process, self.fails, self.timeout_s = name, args, process, fails, timeout_s
        self._stdout: str | None = None

    def output(self) -> str:
        """Its output (stdout and stderr). A non-zero exit fails the test with the end of that output
        (``fails``: a zero exit does, the command must refuse)."""
        if self._stdout is None:
            try:
                self._stdout, _ = self.process.communicate(timeout=self.timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                raise
        name, args = self.name, self.args
        if self.fails:
            assert self.process.returncode != 0, f"{name} {' '.join(args)}\nexited with 0, expected a refusal"
        elif self.process.returncode != 0:
            lines = [line for line in self._stdout.splitlines() if not line.lstrip().startswith(NOISE)]
            tail = "\n".join(lines[-60:])
            raise AssertionError(f"{name} {' '.join(args)}\nexited with {self.process.returncode}:\n{tail}")
        return self._stdout


def start_cli(
    name: str,
    *args: str,
    cwd: Path,
    timeout_s: float = 300.0,
    fails: bool = False,
    tiny_pi05_hub: Path | None = None,
    python_module: bool = False,
    threads: int | None = None,
) -> StartedCli:
    """Start console script ``name`` with ``args`` in ``cwd`` offline and headless, as :func:`run_cli`
    runs it, without waiting: a few independent runs of a module start together (each CLI start is
    mostly LeRobot's imports, about 10 CPU s). ``threads``: torch's (OpenMP's) threads; give runs that
    compute at the same time one each, or their OpenMP threads stall each other on two cores."""
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "MUJOCO_GL": "egl",
        "WANDB_MODE": "disabled",
        "HF_LEROBOT_HOME": str(cwd / "hf_lerobot_home"),
    }
    if threads is not None:
        env["OMP_NUM_THREADS"] = env["MKL_NUM_THREADS"] = str(threads)
    command = [sys.executable, "-m", name] if python_module else [str(BIN / name)]
    if tiny_pi05_hub is not None:
        env["HF_HUB_CACHE"] = str(tiny_pi05_hub)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
        command = [sys.executable, "-m", "tests.helpers.tiny_pi05", "run", name]
    Path(cwd).mkdir(parents=True, exist_ok=True)
    process = subprocess.Popen(
        [*command, *args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    return StartedCli(name, args, process, fails, timeout_s)


def run_cli(name: str, *args: str, **options) -> str:
    """Run console script ``name`` with ``args`` and :func:`start_cli`'s ``options`` (``cwd`` required)
    offline and headless; returns its output (stdout and stderr). A non-zero exit fails the test with the end of that output (``fails``: a
    zero exit does, the command must refuse).

    With ``tiny_pi05_hub`` (the hub cache of tests/helpers/tiny_pi05.py) the script runs through
    ``python -m tests.helpers.tiny_pi05 run``: the stock entry point with the tiny π0.5 sizes in place
    and the stand-in tokenizer found in that cache. ``python_module``: ``name`` is a module run as
    ``python -m name`` (LeRobot's async-inference client and server have no console script)."""
    return start_cli(name, *args, **options).output()
