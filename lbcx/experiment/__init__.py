"""The experiment one config describes: its assembly (:mod:`lbcx.experiment.assembly`)."""
