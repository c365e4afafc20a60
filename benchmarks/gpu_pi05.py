"""π0.5 on a GPU: a bf16 training step (time, peak memory), ``predict_action_chunk`` with and without
RTC guidance, and the stock ``rtc`` engine against ``ff_rtc`` on ur_ff in the real-time simulation.

    python benchmarks/gpu_pi05.py --output benchmarks/results/gpu_pi05.json

The π0.5 is LeRobot's ``PI05Config`` defaults (gemma_2b + gemma_300m, 224 px, 10 flow steps,
~4.1 B parameters; ``--image-size``, ``--inference-steps``, ``--tokenizer-max-length`` change them)
with random weights (timings do not depend on them), so no weights are downloaded. The prompt is
tokenised by the real PaliGemma tokenizer, which must be in the Hugging Face cache (gated: see
docs/pi05-rtc.md; ``lerobot_ff.preflight`` says how to get it). The rollouts go through the stock
``lerobot-rollout`` (``main()``, in this process) with configs/lerobot/sim_rollout_pi05_rtc_spline.yaml;
the policy is the one built here (the rollout's loader is handed it instead of reading 8 GB of random
weights). The baseline (stock ``rtc``) runs in the same process right before ``ff_rtc``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from lerobot_ff.contracts import ACTION_KEYS

REPO = Path(__file__).resolve().parents[1]  # the configs

CONFIG = REPO / "configs" / "lerobot" / "sim_rollout_pi05_rtc_spline.yaml"
CAMERAS = {"front": (320, 240), "wrist": (320, 240)}  # px, as sim_record.yaml
TASK = "Pick up the cube and insert it into the square hole of the fixture."
EXECUTION_HORIZON = 20  # actions, as the rollout config
DELAY = 4  # actions frozen in the guidance for the timing
STATE_DIM = ACTION_DIM = len(ACTION_KEYS)  # ur_ff: x.pos .. rz.pos (m, rad), gripper.pos
# The normalisers' box (m, rad; gripper in [0, 1]) around the simulation's cube, for state and action.
BOX_LOW = np.array([0.2, -0.4, 0.0, -np.pi, -np.pi, -np.pi, 0.0])
BOX_HIGH = np.array([0.7, 0.4, 0.5, np.pi, np.pi, np.pi, 1.0])


def sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def timed(function, repeats: int, device: str) -> list[float]:
    samples = []
    for _ in range(repeats):
        sync(device)
        start = time.perf_counter()
        function()
        sync(device)
        samples.append(time.perf_counter() - start)
    return samples


def make_config(args):
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.policies.pi05 import PI05Config
    from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

    inputs = {OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(STATE_DIM,))}
    for name, (width, height) in CAMERAS.items():
        inputs[f"{OBS_IMAGES}.{name}"] = PolicyFeature(type=FeatureType.VISUAL, shape=(3, height, width))
    sizes = {
        "image_resolution": None if args.image_size is None else (args.image_size, args.image_size),
        "num_inference_steps": args.inference_steps,
        "tokenizer_max_length": args.tokenizer_max_length,
    }
    return PI05Config(
        input_features=inputs,
        output_features={ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIM,))},
        device=args.device,
        dtype=args.dtype,
        gradient_checkpointing=args.gradient_checkpointing,
        push_to_hub=False,
        **{key: value for key, value in sizes.items() if value is not None},
    )


def stats():
    """Statistics of a state and action uniform in the box (every key the normalisers read)."""
    from lerobot.utils.constants import ACTION, OBS_STATE

    low, high = BOX_LOW.astype(np.float32), BOX_HIGH.astype(np.float32)
    span = high - low
    uniform = {"min": low, "max": high, "mean": low + span / 2, "std": span / np.sqrt(12.0)}
    uniform |= {f"q{q:02d}": low + span * q / 100 for q in (1, 10, 50, 90, 99)}
    return {OBS_STATE: uniform, ACTION: uniform}


def raw_batch(batch_size: int, chunk: int, with_action: bool) -> dict:
    batch = {"observation.state": torch.rand(batch_size, STATE_DIM), "task": [TASK] * batch_size}
    for name, (width, height) in CAMERAS.items():
        batch[f"observation.images.{name}"] = torch.rand(batch_size, 3, height, width)
    if with_action:
        batch["action"] = torch.rand(batch_size, chunk, ACTION_DIM)
        batch["action_is_pad"] = torch.zeros(batch_size, chunk, dtype=torch.bool)
    return batch


def bench_training(policy, preprocessor, args) -> dict:
    device = policy.config.device
    batch = preprocessor(raw_batch(args.batch_size, policy.config.chunk_size, with_action=True))
    params = [p for p in policy.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=2.5e-5)
    policy.train()
    bf16 = args.dtype == "bfloat16"

    def step():
        with torch.autocast(device_type=device.split(":")[0], dtype=torch.bfloat16, enabled=bf16):
            loss, _ = policy.forward(batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    if device.startswith("cuda"):
        torch.cuda.reset_peak_memory_stats()
    samples = timed(step, args.train_steps + 1, device)[1:]  # the first step allocates
    peak = torch.cuda.max_memory_allocated() / 2**30 if device.startswith("cuda") else None
    policy.eval()
    return {
        "batch_size": args.batch_size,
        "train_step_median_s": statistics.median(samples),
        "train_step_samples_s": samples,
        "peak_memory_gib": peak,
    }


def bench_inference(policy, preprocessor, args) -> dict:
    from lerobot.policies.rtc import RTCConfig

    device = policy.config.device
    batch = preprocessor(raw_batch(1, policy.config.chunk_size, with_action=False))
    policy.config.rtc_config = None
    policy.init_rtc_processor()
    plain = timed(lambda: policy.predict_action_chunk(batch), args.repeats + 1, device)[1:]
    prefix = policy.predict_action_chunk(batch)[0, :EXECUTION_HORIZON].clone()
    policy.config.rtc_config = RTCConfig(execution_horizon=EXECUTION_HORIZON)
    policy.init_rtc_processor()
    guided = timed(
        lambda: policy.predict_action_chunk(batch, inference_delay=DELAY, prev_chunk_left_over=prefix),
        args.repeats + 1,
        device,
    )[1:]
    policy.config.rtc_config = None
    policy.init_rtc_processor()
    return {
        "predict_chunk_median_s": statistics.median(plain),
        "predict_chunk_rtc_median_s": statistics.median(guided),
        "rtc_over_plain": statistics.median(guided) / statistics.median(plain),
        "predict_chunk_samples_s": plain,
        "predict_chunk_rtc_samples_s": guided,
    }


@contextlib.contextmanager
def policy_for_rollout(policy):
    """lerobot-rollout's loader returns ``policy`` (with its config as the rollout parsed it)."""
    from lerobot.rollout import context

    stock = context._load_pretrained_policy

    def load(policy_config):
        policy.config.rtc_config = policy_config.rtc_config
        return policy

    context._load_pretrained_policy = load
    try:
        yield
    finally:
        context._load_pretrained_policy = stock


def rollout(engine: str, checkpoint: Path, policy, work: Path, args) -> dict:
    from lerobot.policies.rtc.action_queue import ActionQueue
    from lerobot.scripts import lerobot_rollout

    from lerobot_ff.benchmarks.seams import jerk_outliers
    from lerobot_ff.rollout.engine import FFRTCInferenceEngine

    merges, engines = [], []
    stock_merge, stock_start = ActionQueue.merge, FFRTCInferenceEngine.start

    def merge(self, original, processed, real_delay=None, action_index_before_inference=None):
        consumed = (
            None if action_index_before_inference is None else self.last_index - action_index_before_inference
        )
        merges.append({"skip_asked": real_delay, "consumed": consumed})
        return stock_merge(self, original, processed, real_delay, action_index_before_inference)

    def start(self):
        engines.append(self)
        stock_start(self)

    telemetry = work / f"telemetry_{engine}"
    argv = [
        "lerobot-rollout",
        f"--config_path={CONFIG}",
        f"--policy.path={checkpoint}",
        f"--inference.type={engine}",
        f"--device={policy.config.device}",
        f"--duration={args.sim_seconds}",
        "--robot.sim_seed=0",
        f"--robot.telemetry_dir={telemetry}",
        "--robot.workspace_min_m=[-0.9, -0.9, 0.25]",  # random weights: stay above the fixture
        "--return_to_initial_position=false",
    ]
    saved_argv = sys.argv
    ActionQueue.merge, FFRTCInferenceEngine.start = merge, start
    try:
        sys.argv = argv
        with policy_for_rollout(policy):
            lerobot_rollout.main()
    finally:
        sys.argv = saved_argv
        ActionQueue.merge, FFRTCInferenceEngine.start = stock_merge, stock_start
    (log,) = telemetry.glob("*.npz")
    data = np.load(log)
    outliers, _ = jerk_outliers(data["t"], data["xdd_d"][:, :3])
    skips_off = [m for m in merges[1:] if m["skip_asked"] is not None and m["skip_asked"] != m["consumed"]]
    result = {
        "engine": engine,
        "chunks": len(merges),
        "first_chunk_skip": merges[0]["skip_asked"] if merges else None,
        "merges_skipping_other_than_consumed": len(skips_off) + int(bool(merges and merges[0]["skip_asked"])),
        "acceleration_jump_ticks": outliers,
        "reference_velocity_max_mps": float(np.linalg.norm(data["xd_d"][:, :3], axis=1).max()),
    }
    if engines:
        records = list(engines[0].chunk_log)
        result["ff_rtc_summary"] = engines[0].summary()
        result["chunks"] = len(records)
        result["chunk_latency_median_s"] = (
            statistics.median(r.latency_s for r in records) if records else None
        )
        result["first_chunk_skip"] = records[0].skip if records else None
        result["merges_skipping_other_than_consumed"] = sum(r.skip != r.consumed for r in records)
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", required=True, help="JSON file to write")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--dtype", default="bfloat16", choices=["bfloat16", "float32"])
    parser.add_argument("--image-size", type=int, default=None, help="px, square (default PI05Config's)")
    parser.add_argument("--inference-steps", type=int, default=None, help="flow steps (default PI05Config's)")
    parser.add_argument("--tokenizer-max-length", type=int, default=None, help="default PI05Config's")
    parser.add_argument("--gradient-checkpointing", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--batch-size", type=int, default=32, help="training batch")
    parser.add_argument("--train-steps", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5, help="timed predict_action_chunk calls")
    parser.add_argument("--sim-seconds", type=float, default=20.0, help="each rollout's duration (s)")
    args = parser.parse_args(argv)
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise SystemExit("no CUDA device: this benchmark is for a GPU (--device cpu runs it, very slowly)")
    from lerobot_ff.preflight import Pi05PreflightError, check_pi05_tokenizer

    try:  # before π0.5's imports (10 s on 2 cores): a missing tokenizer is said at once
        check_pi05_tokenizer()
    except Pi05PreflightError as exc:
        raise SystemExit(str(exc)) from None
    from lerobot.policies.pi05 import PI05Policy
    from lerobot.policies.pi05.processor_pi05 import make_pi05_pre_post_processors

    import lerobot_ff  # noqa: F401  (ff_rtc, ur_ff)

    config = make_config(args)
    report: dict = {
        "device": args.device,
        "dtype": args.dtype,
        "image_resolution": list(config.image_resolution),
        "num_inference_steps": config.num_inference_steps,
        "tokenizer_max_length": config.tokenizer_max_length,
        "gradient_checkpointing": config.gradient_checkpointing,
    }
    if args.device.startswith("cuda"):
        report["gpu"] = torch.cuda.get_device_name()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        torch.manual_seed(0)
        started = time.perf_counter()
        policy = PI05Policy(config).to(args.device)
        report["build_s"] = time.perf_counter() - started
        report["parameters"] = sum(p.numel() for p in policy.parameters())
        preprocessor, postprocessor = make_pi05_pre_post_processors(config, dataset_stats=stats())
        checkpoint = work / "pretrained_model"  # config and processors only: the rollout reuses `policy`
        config.save_pretrained(checkpoint)
        preprocessor.save_pretrained(checkpoint)
        postprocessor.save_pretrained(checkpoint)
        report["training"] = bench_training(policy, preprocessor, args)
        report["inference"] = bench_inference(policy, preprocessor, args)
        report["rollouts"] = {e: rollout(e, checkpoint, policy, work, args) for e in ("rtc", "ff_rtc")}
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(json.dumps(report, indent=2) + "\n")
    train, infer = report["training"], report["inference"]
    print(f"pi0.5 on {report.get('gpu', args.device)}: {report['parameters']:,} parameters")
    print(
        f"  training step (batch {train['batch_size']}): {train['train_step_median_s']:.3f} s, peak {train['peak_memory_gib']} GiB"
    )
    print(
        f"  predict_action_chunk: {infer['predict_chunk_median_s']:.3f} s plain, "
        f"{infer['predict_chunk_rtc_median_s']:.3f} s with RTC guidance ({infer['rtc_over_plain']:.2f}x)"
    )
    for engine, r in report["rollouts"].items():
        print(
            f"  {engine:>6}: {r['chunks']} chunks, first skip {r['first_chunk_skip']}, "
            f"{r['merges_skipping_other_than_consumed']} merges skipping != consumed, "
            f"{r['acceleration_jump_ticks']} acceleration-jump ticks"
        )
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
