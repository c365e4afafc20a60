# The policy study's pipeline end to end with tiny counts (the test suite runs it; it checks the
# pipeline, not the claim: the policies train for a few steps and fail their trials).
#   python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study_quick
defaults:
  - policy_study
  - _self_

name: policy_study_quick
demonstrations: 2
demo_candidates: 10
max_demo_s: 3.0
policy:
  chunk_size: 10
  n_action_steps: 5
  dim_model: 32
  dim_feedforward: 64
  n_encoder_layers: 1
  n_decoder_layers: 1
  n_vae_encoder_layers: 1
  latent_dim: 8
  use_vae: true
steps: 5
batch_size: 4
trials: 2
timeout_s: 2
workers: 1          # recordings and rollouts in this process: spawning workers costs more here
train_workers: 3    # the three tiny lerobot-train runs at once (each is mostly its start)
cache_dir: outputs/policy_study_quick/cache
