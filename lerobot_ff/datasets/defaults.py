"""The conversion's settings that ``lerobot-ff convert --help`` shows: plain numbers, no imports."""

DEFAULT_SMOOTHING = 0.1
"""Second-difference penalty for fits on frame-rate actions (one sample per knot).

Tying the start makes the unpenalised fit an unstable recursion; 0.1 keeps the acceleration of
0.5 mm measurement noise near 2 m/s² while adding about 0.01 mm of RMS error on smooth motion."""
TELEMETRY_SMOOTHING = 1e-6
"""Penalty for fits on the control-rate log: negligible bias, keeps gaps in the log solvable."""
TELEMETRY_MISMATCH_CHOICES = ("error", "actions")
"""What a missing or foreign log does: refuse the conversion, or fit that episode on its actions."""
FIT_ON_CHOICES = ("telemetry", "actions")
"""What every episode is fitted on: its control-rate log where it has one, or its frame-rate actions
(a recording whose executed reference is not the recorded action, e.g. DART noise injection)."""
