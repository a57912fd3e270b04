"""Controllers, one per file, each behind the interface of :class:`lbcx.inputs.scenario.Controller`."""
