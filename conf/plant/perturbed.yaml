# The simulated building is not the model: each zone's decay and its couplings to outdoor air,
# supply air and its neighbour off by a relative `dynamics` (standard deviation), its coupling to
# the heat gains by `gains`, drawn once from `seed`.  Controllers keep the nominal model; OPT, the
# baseline, plans on this plant, so rel_error_vs_opt counts what the mismatch costs.  sensor_k > 0:
# the controllers read the zone temperatures off by N(0, sensor_k^2) K on the test days.
_target_: lbcx.plants.rom.Perturbed
name: perturbed
dynamics: 0.05
gains: 0.1
seed: 0
sensor_k: 0.0
