# The paper's teleoperation study in simulation: every controller at 5, 15, 60 and 500 Hz.
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep
# In shards (4 controllers x 4 rates x 2 blocks of 10 seeds = 32 jobs), then merged:
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep \
#       --multirun hydra/launcher=joblib        # or submitit_slurm, ray (hydra/launcher/*.yaml)
#   lerobot-ff report multirun/<date>/<time>
defaults:
  - sweep
  - _self_

name: rate_sweep
rates_hz: [5, 15, 60, 500]
stiffness_n_per_m: [500]
seeds: 20
seeds_per_shard: 10
