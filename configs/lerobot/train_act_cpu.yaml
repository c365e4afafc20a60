# lerobot-train: the pi0.5 training path (train_pi05_pose.yaml / train_pi05_spline.yaml) with a
# CPU-sized ACT instead of pi0.5, so record -> convert -> train -> rollout runs on a laptop without
# a GPU, weights or tokenizer. Same dataset, chunk of 50 actions, no relative actions.
#
#   lerobot-train --config_path=configs/lerobot/train_act_cpu.yaml \
#       --dataset.repo_id=local/ff_cube_in_hole_bspline --dataset.root=outputs/datasets/ff_cube_in_hole_bspline
#   lerobot-rollout --config_path=configs/lerobot/sim_rollout.yaml --robot.reference_mode=spline \
#       --policy.path=outputs/train/act_cpu_ff_cube_in_hole/checkpoints/last/pretrained_model
#
# ACT has no RTC (lerobot-rollout refuses --inference.type=rtc/ff_rtc for it): roll it out with the
# default synchronous engine. No ImageNet backbone weights (they cannot be downloaded offline);
# one encoder and one decoder layer of width 64. About 0.2 s per step on two cores at batch 8.
dataset:
  repo_id: local/ff_cube_in_hole
  root: outputs/datasets/ff_cube_in_hole
  video_backend: pyav
policy:
  type: act
  device: cpu
  pretrained_backbone_weights: null
  dim_model: 64
  n_heads: 2
  dim_feedforward: 128
  n_encoder_layers: 1
  n_decoder_layers: 1
  n_vae_encoder_layers: 1
  latent_dim: 16
  chunk_size: 50
  n_action_steps: 50
  push_to_hub: false
output_dir: outputs/train/act_cpu_ff_cube_in_hole
job_name: act_cpu_ff_cube_in_hole
steps: 2000
batch_size: 8
num_workers: 2
save_freq: 1000
log_freq: 100
wandb:
  enable: false
