"""``python -m lerobot_ff.experiments.policy_study``: the study's Hydra app (:mod:`.app`)."""

from lerobot_ff.experiments.policy_study.app import main

main()
