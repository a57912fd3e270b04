"""Controllers, one per file, each behind the interface of :class:`lbcx.inputs.scenario.Controller`, each
setting its facts (:class:`lbcx.controllers.base.ControllerBase`) as class attributes."""
