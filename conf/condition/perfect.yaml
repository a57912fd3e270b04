# @package _global_
# Robustness conditions (conf/experiment/robustness.yaml): perfect information, the paper's setting.
condition: perfect
