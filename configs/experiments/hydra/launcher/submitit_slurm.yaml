# Shards as a Slurm job array (hydra-submitit-launcher, pip install 'lerobot_robot_ff[launchers]').
# Run from a login node, in a checkout on a file system the compute nodes share (each job writes
# its results.json under hydra.sweep.dir); set the partition and account of your cluster:
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep \
#       --multirun hydra/launcher=submitit_slurm hydra.launcher.partition=cpu seeds_per_shard=10
#   lerobot-ff report multirun/<date>/<time>       # when the array is done (squeue -u $USER)
# The command returns when every job has finished; submitit's logs are in <sweep dir>/.submitit/.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60  # per job; a shard of 10 episodes takes a few minutes of one core
cpus_per_task: 1  # lock-step MuJoCo episodes run on one core
gpus_per_node: null
tasks_per_node: 1
mem_gb: 4
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 256  # jobs of the array running at once
setup:  # run in each job before the task (headless MuJoCo, no downloads)
  - export MUJOCO_GL=egl
  - export HF_HUB_OFFLINE=1
