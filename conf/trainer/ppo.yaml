# PPO for RLC (RLlib).  Training stops at the first budget reached (null: no limit from that one).
name: ppo
iterations: 50
env_steps: null
wall_s: null
lr: 5.0e-5
# Environment steps per update (14 days of 288 steps) and per SGD minibatch.
train_batch_size: 4032
minibatch_size: 576
num_epochs: 10
gamma: 0.99
lambda_: 0.95
clip_param: 0.2
entropy_coeff: 0.0
# The value loss is clipped at vf_clip_param; PPO sees reward_scale x (-stage cost), so that a
# day's return is O(10), not O(1000) (curves stay in cost units).
vf_clip_param: 10.0
reward_scale: 0.01
# The Gaussian policy's initial log std in the [-1, 1] action space (null: RLlib's, std about 1).
init_log_std: null
# Sampling: 0 runners samples in the driver; N remote runners with M environments each (a gymnasium
# vector env: RLlib's per-step overhead is paid once per vector step).  One PPO iteration (4032 steps,
# TOU K=3, 2-core machine): 1 runner x 1 env 6.9 s, 1 x 8 2.1 s, 2 x 8 1.8 s, 0 x 8 (in the driver) 2.4 s.
# Yet 2 x 8 learned worse per wall second (TOU K=3, lr 3e-4: +78% vs OPT after 15 min; 1 x 1: +56%):
# its 16 environments start their days together, so each batch holds the same hours of 16 days.
num_env_runners: 1
num_envs_per_env_runner: 1
# null: start Ray locally (num_cpus: null = all); "auto" or "ray://host:10001" attaches to a cluster.
ray_address: null
num_cpus: null
val_every: 5
checkpoint_every: 5
# A run id: continue that run from its last checkpoint.
resume_from: null
