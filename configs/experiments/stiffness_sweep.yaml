# Compliance vs speed: every controller at 15 Hz over a range of translational stiffness (N/m).
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name stiffness_sweep
# In shards (4 controllers x 4 stiffnesses = 16 jobs of 10 seeds), then merged:
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name stiffness_sweep \
#       --multirun hydra/launcher=joblib
#   lerobot-ff report multirun/<date>/<time>
defaults:
  - sweep
  - _self_

name: stiffness_sweep
rates_hz: [15]
stiffness_n_per_m: [250, 500, 1000, 2000]
seeds: 10
