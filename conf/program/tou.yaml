# Time-of-use (paper section 5.1.1): peak price in [peak_start, peak_end), else off-peak.
_target_: lbcx.inputs.programs.TOU
name: tou
peak_price: 10.0
offpeak_price: 1.0
peak_start: "12:00"
peak_end: "18:00"
