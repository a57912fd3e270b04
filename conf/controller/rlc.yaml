# RLC: PPO on the building environment (Ray RLlib, new API stack, torch; paper section 3.5).
defaults:
  - /trainer@_global_.trainer: ppo
_target_: lbcx.controllers.rlc.RLC
name: rlc
program: ${program.name}
lookahead: ${lookahead}
# Policy and value network sizes per program (the paper: [512, 512] for TOU and RTP, [32, 32] for
# PC; here [256, 256] for TOU and RTP, whose PPO updates cost half as much on two cores:
# docs/decisions.md); `hidden` overrides them for every program.
hidden_by_program: {tou: [256, 256], rtp: [256, 256], pc: [32, 32]}
hidden: null
trainer: ${trainer}
# A run id: evaluate that run's best checkpoint, no training.
checkpoint: null
seed: ${seed}
progress: ${progress}
