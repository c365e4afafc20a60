"""``--inference.type=ff_rtc`` for the stock ``lerobot-rollout``: Real-Time Chunking without 0.6.1's
two queue defects (see :mod:`lerobot_ff.rollout.queue` and :mod:`lerobot_ff.rollout.engine`).

Importing this package is cheap; :func:`lerobot_ff.rollout.hook.install` registers ``ff_rtc`` once
``lerobot.rollout`` is imported (``import lerobot_ff`` arranges it). The engine and its config wrap
LeRobot 0.6.1 internals and refuse any other version.
"""
