# lerobot-train: pi0.5 fine-tuned from lerobot/pi05_base on a pose dataset (recorded with
# sim_record.yaml or ur_record.yaml), the paper's recipe: 40,000 steps at batch 32, bfloat16,
# gradient checkpointing, quantile normalisation of state and action.
#
#   lerobot-train --config_path=configs/lerobot/train_pi05_pose.yaml \
#       --dataset.repo_id=local/ff_cube_in_hole --dataset.root=outputs/datasets/ff_cube_in_hole
#
# Needs in the Hugging Face cache (docs/pi05-rtc.md): lerobot/pi05_base and the gated
# tokenizer google/paligemma-3b-pt-224; lerobot_ff's preflight stops with what is missing instead
# of training a randomly initialised model. One 80 GB GPU holds batch 32 with these settings; on N
# GPUs run it under `accelerate launch --num_processes N` with --batch_size=32/N (docs/simulation.md, "Training on several processes or GPUs").
# use_relative_actions stays false: relative steps subtract the measured (compliant) pose from the
# actions, which for control points or admittance targets is not the commanded motion.
# Roll it out with sim_rollout_pi05_rtc.yaml / ur_rollout_pi05_rtc.yaml (reference_mode
# finite_difference).
dataset:
  repo_id: local/ff_cube_in_hole
  root: outputs/datasets/ff_cube_in_hole
  video_backend: pyav
policy:
  type: pi05
  pretrained_path: lerobot/pi05_base
  device: cuda
  dtype: bfloat16
  gradient_checkpointing: true
  use_relative_actions: false
  chunk_size: 50
  n_action_steps: 50
  normalization_mapping:
    VISUAL: IDENTITY
    STATE: QUANTILES
    ACTION: QUANTILES
  push_to_hub: false
output_dir: outputs/train/pi05_ff_cube_in_hole
job_name: pi05_ff_cube_in_hole
steps: 40000
batch_size: 32
num_workers: 8
save_freq: 5000
log_freq: 100
wandb:
  enable: false
