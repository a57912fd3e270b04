# PPO for RLC (RLlib).  Training stops at the first budget reached (null: no limit from that one).
name: ppo
iterations: 50
env_steps: null
wall_s: null
# A number, or RLlib's schedule [[env_steps, lr], ...] from step 0, linear between its points
# (e.g. [[0, 3.0e-4], [2000000, 3.0e-5]] anneals over about an hour of sampling on this machine).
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
# The Gaussian policy's initial log std in the [-1, 1] action space (null: RLlib's, std about 1;
# -1 learned much slower: +213% vs OPT after 10 min against +51%).
init_log_std: null
# Sampling: 0 runners samples in the driver; N remote runners with M environments each, stepped as
# one gymnasium vector env (RLlib's per-step overhead is paid once per vector step).  TOU K=3, lr
# 3e-4, 2-core machine: 1 runner x 1 env about 6.9 s per 4032-step iteration, +24.8% vs OPT after
# 60 min; 1 x 8 with batches of 16 whole days (train_batch_size 4608) about 4.8 s per iteration,
# yet +104% / +91% / +88% after 15 / 30 / 60 min (another seed: +49.6% after 15 min).
num_env_runners: 1
num_envs_per_env_runner: 1
# null: start Ray locally (num_cpus: null = all); "auto" or "ray://host:10001" attaches to a cluster.
ray_address: null
num_cpus: null
val_every: 5
checkpoint_every: 5
# A run id: continue that run from its last checkpoint.
resume_from: null
