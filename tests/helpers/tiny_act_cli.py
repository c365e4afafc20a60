"""The smallest ACT that lerobot-train runs on the CPU offline in a few steps (e2e tests)."""

TINY_ACT = (
    "--policy.device=cpu",
    "--policy.pretrained_backbone_weights=null",  # torchvision weights cannot be downloaded offline
    "--policy.dim_model=32",
    "--policy.n_heads=2",
    "--policy.dim_feedforward=64",
    "--policy.n_encoder_layers=1",
    "--policy.n_decoder_layers=1",
    "--policy.n_vae_encoder_layers=1",
    "--policy.latent_dim=8",
    "--policy.chunk_size=10",
    "--policy.n_action_steps=10",
    "--batch_size=2",
    "--num_workers=0",
    "--log_freq=1",
)
