# @package _global_
# The probe's rollouts (issue 23): about 20 trials per row on scene seeds 200-219, held out from
# the demonstrations (candidates from demo_first_seed, 1000 on) and from the full study's 200
# rollout seeds (0-199), so that levers chosen on the probe are not chosen on the study's trials.
# Cached datasets and checkpoints only (build_missing: false); the cache keys leave these out.
# On another study: --config-name policy_study_quick +probe=rollouts (the suite's test does).
name: policy_study_probe
trials: 20
first_seed: 200
build_missing: false
