"""What ``import lerobot_ff`` adds to LeRobot 0.6.1's ``RobotClient`` (``lerobot.async_inference.robot_client``).

The stock client calls ``register_third_party_plugins()`` before it parses its config, so with
``--robot.type=ur_ff`` this package is imported first. Three methods of ``RobotClient`` are wrapped
(their signatures are :data:`WRAPPED_SIGNATURES`, pinned by ``tests/async_inference/test_hook.py``):

- ``__init__``: before the robot is made and connected, a ``ur_ff`` checks the client's rate and
  aggregate function (:func:`lerobot_ff.robots.ur_ff.async_settings.check_async_client`); after it,
  the client's gRPC stub is watched: a call that finds the server gone (``UNAVAILABLE``) once the
  client has started ends the client's loops (``shutdown_event``), so the stock ``finally`` calls
  ``stop()``, which disconnects the robot: its reference comes to rest at the last target, the
  control loop stops and the telemetry is saved. The stock client would instead hold the robot
  connected forever, logging one error per attempt;
- ``_aggregate_action_queues``: a chunk whose actions have another dimension than the robot's
  ``action_features`` or non-finite values is refused whole before any of it enters the queue
  (the stock client would index the robot's keys into the tensor, silently dropping extra values,
  or hand NaN to the robot), and the client stops the same way, the cause named;
- ``stop``: logs the cause that stopped the client, if any (:attr:`STOP_CAUSE` on the client).

Only on LeRobot 0.6.1 (:func:`lerobot_ff.compat.require_supported_lerobot`); on another version the
stock client runs untouched, with a warning. ``python -m lerobot.async_inference.robot_client``
runs the module as ``__main__``: its ``RobotClient`` is wrapped there too.
"""

from __future__ import annotations

import functools
import logging
import sys

from lerobot_ff.compat import UnsupportedLeRobotVersion, require_supported_lerobot, when_imported

logger = logging.getLogger(__name__)

WHAT = "lerobot_ff.async_inference (robot_client driving ur_ff)"
CLIENT_MODULE = "lerobot.async_inference.robot_client"
HOOK_MARK = "lerobot_ff_stock"  # attribute of a wrapper: the stock function it wraps
STOP_CAUSE = "lerobot_ff_stop_cause"  # attribute of a client that lerobot_ff stopped: why
WRAPPED_SIGNATURES = {
    "__init__": ("self", "config"),
    "_aggregate_action_queues": ("self", "incoming_actions", "aggregate_fn"),
    "stop": ("self",),
}


class ChunkRefused(ValueError):
    """An action chunk from the policy server that must not reach the robot."""


def check_chunk(timed_actions, action_dim: int) -> None:
    """Raise :class:`ChunkRefused` unless every action of the chunk is ``action_dim`` finite numbers."""
    import torch

    for timed in timed_actions:
        action = timed.get_action()
        if not isinstance(action, torch.Tensor) or tuple(action.shape) != (action_dim,):
            shape = tuple(action.shape) if isinstance(action, torch.Tensor) else type(action).__name__
            raise ChunkRefused(
                f"action #{timed.get_timestep()} of the chunk has shape {shape}, the robot takes "
                f"({action_dim},): is the server running a policy trained for this robot?"
            )
        if not bool(torch.isfinite(action).all()):
            raise ChunkRefused(
                f"action #{timed.get_timestep()} of the chunk is not finite: {action.tolist()}"
            )


def stop_client(client, cause: str) -> None:
    """End the client's loops for ``cause`` (the first cause is kept); its ``stop()`` disconnects the robot."""
    if getattr(client, STOP_CAUSE, None) is None:
        setattr(client, STOP_CAUSE, cause)
        logger.error("robot_client stopping: %s", cause)
    client.shutdown_event.set()


class WatchedStub:
    """The client's gRPC stub; a call that finds the server gone once the client runs stops it."""

    def __init__(self, stub, client):
        self._stub, self._client = stub, client

    def __getattr__(self, name):
        method = getattr(self._stub, name)
        if not callable(method):
            return method

        @functools.wraps(method)
        def call(*args, **kwargs):
            import grpc

            try:
                return method(*args, **kwargs)
            except grpc.RpcError as exc:
                code = exc.code() if callable(getattr(exc, "code", None)) else None
                if code == grpc.StatusCode.UNAVAILABLE and self._client.running and name != "Ready":
                    details = exc.details() if callable(getattr(exc, "details", None)) else exc
                    stop_client(
                        self._client,
                        f"policy server {self._client.server_address} lost during {name} "
                        f"(UNAVAILABLE: {details}): the robot holds its last target and stops",
                    )
                raise

        return call


def _is_ur_ff(robot_config) -> bool:
    return getattr(robot_config, "type", None) == "ur_ff"


def _wrap_init(stock):
    @functools.wraps(stock)
    def __init__(self, config):
        if _is_ur_ff(config.robot):
            from lerobot_ff.robots.ur_ff.async_settings import check_async_client

            check_async_client(config.robot, config.fps, config.aggregate_fn_name)
        stock(self, config)
        self.stub = WatchedStub(self.stub, self)

    return __init__


def _wrap_aggregate(stock):
    @functools.wraps(stock)
    def _aggregate_action_queues(self, incoming_actions, aggregate_fn=None):
        try:
            check_chunk(incoming_actions, len(self.robot.action_features))
        except ChunkRefused as exc:
            stop_client(self, f"refused an action chunk from the policy server: {exc}")
            return None
        return stock(self, incoming_actions, aggregate_fn)

    return _aggregate_action_queues


def _wrap_stop(stock):
    @functools.wraps(stock)
    def stop(self):
        cause = getattr(self, STOP_CAUSE, None)
        if cause is not None:
            logger.error("robot_client stopped by lerobot_ff: %s", cause)
        return stock(self)

    return stop


WRAPPERS = {"__init__": _wrap_init, "_aggregate_action_queues": _wrap_aggregate, "stop": _wrap_stop}


def install_on(client_class) -> bool:
    """Wrap :data:`WRAPPED_SIGNATURES`' methods of ``client_class`` once; False on another LeRobot."""
    try:
        require_supported_lerobot(WHAT)
    except UnsupportedLeRobotVersion as exc:
        logger.warning("%s The stock robot_client runs without it.", exc)
        return False
    for name, wrap in WRAPPERS.items():
        method = getattr(client_class, name)
        if not hasattr(method, HOOK_MARK):
            wrapper = wrap(method)
            setattr(wrapper, HOOK_MARK, method)
            setattr(client_class, name, wrapper)
    return True


def install() -> bool:
    return install_on(sys.modules[CLIENT_MODULE].RobotClient)


def stock_of(method):
    """The stock function a wrapper wraps (the method itself if it is not wrapped)."""
    return getattr(method, HOOK_MARK, method)


def install_when_client_loads() -> None:
    """:func:`install` once ``lerobot.async_inference.robot_client`` is imported, and at once on the
    ``__main__`` of ``python -m lerobot.async_inference.robot_client`` (plugins load after its classes)."""
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if spec is not None and spec.name == CLIENT_MODULE and hasattr(main, "RobotClient"):
        install_on(main.RobotClient)
    when_imported(CLIENT_MODULE, install)
