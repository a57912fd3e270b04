# hydra/launcher=ray: Hydra's Ray launcher (the hydra-ray-launcher plugin) runs each multirun job as a Ray task.
# This file is found before the plugin's own `ray` config, so it repeats that config's keys (Hydra also checks
# it against the plugin's schema of the same name, and warns that such matching is deprecated).
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  # Keyword arguments of ray.init: address null starts a local Ray, `auto` or host:port attaches to a running one.
  init:
    address: null
    # The launcher sets 75 MiB here when the key is absent, and ray.init refuses any value when it attaches to a
    # cluster; null lets Ray size a local object store itself and a cluster keep its own.
    object_store_memory: null
    # The launching shell's LBCX_DATA_DIR and MLFLOW_TRACKING_URI (paths made absolute), those set, for
    # every task: tasks otherwise run in the folder and environment `ray start` ran in.  (run.py makes a
    # relative sqlite path given as mlflow.tracking_uri= absolute against the launch folder too.)
    runtime_env:
      env_vars: ${lbcx_task_env:}
  # Keyword arguments of ray.remote for each job: `+hydra.launcher.ray.remote.num_cpus=N`.
  remote: {}
