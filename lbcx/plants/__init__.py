"""The building the closed loop runs: the plant interface (:mod:`lbcx.plants.base`) and its implementations.

* :mod:`lbcx.plants.rom`: the reduced-order model as the plant, exact (``plant=nominal``) or with
  perturbed coefficients (``plant=perturbed``), and the zone temperature :class:`~lbcx.plants.rom.Sensors`.

Controllers never see a plant: they plan or train on a model (a :class:`~lbcx.building.physics.Building`);
the loop (:func:`lbcx.loop.simulate.simulate`) reads the plant's sensors, hands the controller's action to
the plant, and charges the program's cost on what the plant reports it applied and metered.
"""
