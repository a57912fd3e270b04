# PPO for RLC (RLlib).  Training stops at the first budget reached (null: no limit from that one).
name: ppo
iterations: 50
env_steps: null
wall_s: null
# A number, or RLlib's schedule [[env_steps, lr], ...] from step 0, linear between its points
# (e.g. [[0, 3.0e-4], [2000000, 3.0e-5]] anneals over about an hour of sampling on this machine).
lr: 5.0e-5
# Environment steps per update (16 days of 288 steps: 2 per environment of the 1 x 8 sampling
# below) and per SGD minibatch.
train_batch_size: 4608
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
# Stabilisers of continuous-control PPO (CleanRL's): the gradient's global norm clipped at
# grad_clip (null: none, RLlib's default) and one learned log std per action (free_log_std; false:
# the policy network outputs it per state, RLlib's default).  use_kl_loss: PPO's adaptive KL penalty
# beside the clipped objective (RLlib's default).  With grad_clip and free_log_std PPO comes far
# closer to OPT in the same training time than without them.
grad_clip: 0.5
use_kl_loss: true
free_log_std: true
# The Gaussian policy's initial log std in the [-1, 1] action space (null: RLlib's, std about 1;
# a smaller start such as -1 learns more slowly).
init_log_std: null
# Sampling: 0 runners samples in the driver; N remote runners with M environments each, stepped as
# one gymnasium vector env (RLlib's per-step overhead is paid once per vector step): 1 runner x 8
# envs samples about twice as many steps per second as 1 x 1.
num_env_runners: 1
num_envs_per_env_runner: 8
# null: start Ray locally (num_cpus: null = all); "auto" or "ray://host:10001" attaches to a cluster.
ray_address: null
num_cpus: null
val_every: 5
checkpoint_every: 5
# A run id: continue that run from its last checkpoint.
resume_from: null
