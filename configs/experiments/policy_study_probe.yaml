# The probe of the policy study (issue 23): the committed study's settings (policy_study.yaml) and
# its cached datasets and checkpoints, 20 trials per row on seeds 200-219 (probe/rollouts.yaml),
# the placement probe and the failure causes in table_ii.md: a few minutes, the quick measure of
# every lever (docs/EXPERIMENTS.md, *The probe preset*).
#   python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study_probe
# Without the study's cache it stops; build it once (about an hour on 2 cores at 72 epochs) with build_missing=true.
defaults:
  - policy_study
  - probe: rollouts
  - _self_
