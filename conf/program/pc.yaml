# Power-constrained: flat price, power limit (kW) lower during the DR event,
# penalty nu * (P - limit)_+^2 per step.
_target_: lbcx.inputs.programs.PC
name: pc
price: 1.0
limit_event: 15.0
limit_base: 25.0
event_start: "12:30"
event_end: "16:30"
nu: 10.0
