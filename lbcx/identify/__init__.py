"""System identification of the five-zone ROM from a building's own operating data.

:mod:`lbcx.identify.data` reads and checks a trajectory table (the ``trajectories.parquet`` of an
lbcx run, by run id, or a user's CSV or parquet of the same columns); :mod:`lbcx.identify.fit`
fits each zone's ``A`` and ``B`` coefficients (the model's ``C`` and ``mean_output``
normalisation, neighbours and HVAC coefficients kept from a prior model) and measures the fit on
held-out days; :mod:`lbcx.identify.model_file` writes the result as a readable YAML model file
that ``building.model=<file>`` loads in place of the published ``models.p``.
"""

from lbcx.identify.data import Trajectories, load_trajectories
from lbcx.identify.fit import Fit, identify, one_step_rmse, open_loop_rmse
from lbcx.identify.model_file import save_model

__all__ = ["Fit", "Trajectories", "identify", "load_trajectories", "one_step_rmse", "open_loop_rmse", "save_model"]
