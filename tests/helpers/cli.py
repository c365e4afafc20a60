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


class StartedProcess:
    """A process started by :func:`start_cli` or :func:`start_python`; :meth:`output` waits for it
    and checks how it exited."""

    def __init__(
        self,
        name: str,
        args: tuple[str, ...],
        process: subprocess.Popen,
        timeout_s: float,
        status: int | None,
    ):
        self.name, self.args, self.process, self.timeout_s = name, args, process, timeout_s
        self.status = status  # the exit status expected; None: any but 0 (a refusal)
        self._stdout: str | None = None
        self._stderr: str | None = None

    def _wait(self) -> None:
        if self._stdout is None:
            try:
                self._stdout, self._stderr = self.process.communicate(timeout=self.timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                raise
            self._stderr = self._stderr or ""

    def output(self) -> str:
        """Its standard output (and error, unless started with ``stderr_apart``). Another exit than
        the one expected fails the test with the end of what it wrote."""
        self._wait()
        name, args, code = self.name, self.args, self.process.returncode
        if self.status is None:
            assert code != 0, f"{name} {' '.join(args)}\nexited with 0, expected a refusal"
        elif code != self.status:
            written = (self._stdout + "\n" + self._stderr).splitlines()
            tail = "\n".join([line for line in written if not line.lstrip().startswith(NOISE)][-60:])
            raise AssertionError(
                f"{name} {' '.join(args)}\nexited with {code}, expected {self.status}:\n{tail}"
            )
        return self._stdout


def start_python(
    *args: str,
    cwd: Path | str = "/",
    env: dict[str, str] | None = None,
    timeout_s: float = 300.0,
    status: int | None = 0,
    stderr_apart: bool = False,
) -> StartedProcess:
    """Start a fresh ``python ARGS`` (this interpreter, in ``cwd``, with ``env`` added to the
    environment), without waiting: a few independent processes start together, each mostly its
    imports. ``status``: the exit expected (None: a refusal); ``stderr_apart``: :meth:`~StartedProcess.output`
    returns standard output alone."""
    process = subprocess.Popen(
        [sys.executable, *args],
        cwd=cwd,
        env={**os.environ, **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE if stderr_apart else subprocess.STDOUT,
        text=True,
    )
    return StartedProcess("python", args, process, timeout_s, status)


def start_cli(
    name: str,
    *args: str,
    cwd: Path,
    timeout_s: float = 300.0,
    fails: bool = False,
    tiny_pi05_hub: Path | None = None,
    python_module: bool = False,
    threads: int | None = None,
) -> StartedProcess:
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
    return StartedProcess(name, args, process, timeout_s, None if fails else 0)


def run_cli(name: str, *args: str, **options) -> str:
    """Run console script ``name`` with ``args`` and :func:`start_cli`'s ``options`` (``cwd`` required)
    offline and headless; returns its output (stdout and stderr). A non-zero exit fails the test with the end of that output (``fails``: a
    zero exit does, the command must refuse).

    With ``tiny_pi05_hub`` (the hub cache of tests/helpers/tiny_pi05.py) the script runs through
    ``python -m tests.helpers.tiny_pi05 run``: the stock entry point with the tiny π0.5 sizes in place
    and the stand-in tokenizer found in that cache. ``python_module``: ``name`` is a module run as
    ``python -m name`` (LeRobot's async-inference client and server have no console script)."""
    return start_cli(name, *args, **options).output()
