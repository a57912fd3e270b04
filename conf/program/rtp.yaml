# Real-time pricing: the realised RTP is charged; controllers see the day-ahead price (DAP).
# event_* is only the typical high-price window used by the rule-based controller.
_target_: lbcx.inputs.programs.RTP
name: rtp
charged: RTP
forecast: DAP
event_start: "12:00"
event_end: "18:00"
