# The paper's policy study (Table II, cumulative success) in simulation; docs/EXPERIMENTS.md.
#   python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study
# Smoke run of the pipeline (tiny counts, checks nothing about the claim): --config-name policy_study_quick
# Recorded datasets and trained checkpoints are cached under cache_dir by a hash of their settings:
# a re-run with the same settings skips them (delete the folder to redo them).
defaults:
  - policy_study_schema
  - _self_
hydra:
  job:
    name: policy_study   # not the app module's name (app): the run's log stays policy_study.log

name: policy_study
# demonstrations: the scripted operator through record(), the same seeds with both controllers
demonstrations: 50       # episodes per dataset (one trial each)
demo_first_seed: 1000    # screened from here; rollouts use seeds first_seed .. (disjoint)
demo_candidates: 200
tail_s: 1.0              # s recorded after the slower controller's completion
rate_hz: 15              # dataset fps = action rate = spline knot rate
stiffness_n_per_m: 500
mass_kg: 5
operator:                # the demonstrations' operator (ff_scripted fields): less precise than the default
  perception_error_m: 0.0015  # (0.6 mm), so it jams now and then, and it searches after a jam,
  search_step_m: 0.002        # pecking 2 mm around it: demonstrations of recovering near the hole
  # dart_noise_m: 0.002      # (lever, not adopted) the robot executes a lateral offset near the hole, the
                              # dataset records the operator's action: docs/EXPERIMENTS.md, "Levers of issue 23"
# what the policy sees beside the TCP pose, gripper and cube (ur_ff options; at these defaults they
# stay out of the cache keys and results): the conditioned wrench fx.N .. tz.Nm and the reference
# pose x_d.pos .. rz_d.pos in observation.state, the cube's pose in the base or hole frame
observe_wrench: false
observe_reference: false
sim_environment_frame: base
# training: stock lerobot-train, the same for the three datasets
policy_type: act
policy:                  # --policy.<key>=<value>: a small state-based ACT (no images, no VAE)
  chunk_size: 20         # 1.33 s at 15 Hz
  n_action_steps: 10     # a new chunk every 10 frames (the seams)
  dim_model: 128
  dim_feedforward: 512
  n_heads: 4
  n_encoder_layers: 2
  n_decoder_layers: 1
  use_vae: false         # the operator's demonstrations are one mode per state
  normalization_mapping: # ACT's default leaves ENV (observation.environment_state, the cube's pose) raw
    {VISUAL: MEAN_STD, STATE: MEAN_STD, ENV: MEAN_STD, ACTION: MEAN_STD}
train:                   # other lerobot-train options (--<key>=<value>, nested keys dotted): instead of ACT's
  use_policy_training_preset: false  # constant-lr preset, AdamW with warm-up and cosine decay (more successes:
  optimizer: {type: adamw, lr: 3.0e-4, weight_decay: 1.0e-4}  # docs/EXPERIMENTS.md, "Why the policies fail")
  scheduler: {type: cosine_decay_with_warmup, num_warmup_steps: 300, num_decay_steps: 48000, peak_lr: 3.0e-4, decay_lr: 3.0e-6}
steps: 48000             # 72 epochs (the epochs lever, probed: 12 / 36 / 72 / 144 epochs; docs/EXPERIMENTS.md)
batch_size: 16
train_seed: 1000
torch_threads: 1         # one thread per process: OpenMP threads stall on an oversubscribed CPU
# rollouts
rows: [position, finite_difference, spline_velocity, spline_acceleration, ablation]
trials: 200              # per row (>= 50): 17-29 successes per row, enough for a Welch test (50 gave 3-11)
first_seed: 0
timeout_s: 20
workers: 3               # processes for the recordings, trainings and rollouts
cache_dir: outputs/policy_study/cache
