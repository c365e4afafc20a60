# Shards of a sweep (or the policy study) as parallel processes on this machine (hydra-joblib-launcher,
# pip install 'lerobot_robot_ff[launchers]'). Each worker process imports LeRobot once and runs job
# after job, so use it for sweeps of many shards; on a busy 2-core machine one process is as fast.
#   python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep \
#       --multirun hydra/launcher=joblib hydra.launcher.n_jobs=8
#   lerobot-ff report multirun/<date>/<time>
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: -1  # parallel jobs; -1: one per CPU
backend: null  # loky (processes) by default
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
