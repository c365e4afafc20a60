# Shards as Ray tasks (hydra-ray-launcher, pip install 'lerobot_robot_ff[launchers]'): on a local Ray
# instance started for the sweep (address null), or on a running cluster (address auto on its head
# node, after `ray start --head` there and `ray start --address=<head>:6379` on the workers; every
# node needs this project installed and the sweep directory on a shared file system).
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep \
#       --multirun hydra/launcher=ray hydra.launcher.ray.init.address=auto
#   lerobot-ff report multirun/<date>/<time>
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null  # null: start a local Ray; auto: join the cluster this node belongs to
    num_cpus: null  # local Ray only: CPUs it may use (null: all)
  remote:
    num_cpus: 1  # per shard: lock-step MuJoCo episodes run on one core
