# The paper's policy study (Table II, cumulative success) in simulation; docs/EXPERIMENTS.md.
#   python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study
# Smoke run of the pipeline (tiny counts, checks nothing about the claim): --config-name policy_study_quick
# Recorded datasets and trained checkpoints are cached under cache_dir by a hash of their settings:
# a re-run with the same settings skips them (delete the folder to redo them).
defaults:
  - policy_study_schema
  - _self_

name: policy_study
# demonstrations: the scripted operator through record(), the same seeds with both controllers
demonstrations: 50       # episodes per dataset (one trial each)
demo_first_seed: 1000    # screened from here; rollouts use seeds first_seed .. (disjoint)
demo_candidates: 200
tail_s: 1.0              # s recorded after the slower controller's completion
rate_hz: 15              # dataset fps = action rate = spline knot rate
stiffness_n_per_m: 500
mass_kg: 5
# training: stock lerobot-train, the same for the three datasets
policy_type: act
policy:                  # --policy.<key>=<value>: a small state-based ACT (no images)
  chunk_size: 20
  n_action_steps: 10
  dim_model: 256
  dim_feedforward: 1024
  n_encoder_layers: 2
  n_decoder_layers: 1
  n_vae_encoder_layers: 2
steps: 3000
batch_size: 32
train_seed: 1000
torch_threads: 2
# rollouts
rows: [position, finite_difference, spline_velocity, spline_acceleration, ablation]
trials: 50
first_seed: 0
timeout_s: 20
workers: 2
cache_dir: outputs/policy_study/cache
