# RLC: PPO on the building environment (Ray RLlib, new API stack, torch; paper section 3.5).
defaults:
  - /trainer@_global_.trainer: ppo
_target_: lbcx.controllers.rlc.RLC
name: rlc
program: ${program.name}
lookahead: ${lookahead}
# Policy and value network sizes per program (paper: [512, 512] TOU/RTP, [32, 32] PC);
# `hidden` overrides them for every program.
hidden_by_program: {tou: [512, 512], rtp: [512, 512], pc: [32, 32]}
hidden: null
trainer: ${trainer}
# A run id: evaluate that run's best checkpoint, no training.
checkpoint: null
seed: ${seed}
progress: ${progress}
