"""lbcx experiment entry point (Hydra app).

    python run.py                                   # RBC vs OPT on TOU, 31 August test days
    python run.py controller=opt program=pc
    python run.py -m controller=rbc,opt program=tou,rtp,pc

Results go to the MLflow store (default sqlite:///runs/mlflow.db):
    mlflow ui --backend-store-uri sqlite:///runs/mlflow.db

A bad config or input file stops the run before any work with one line naming the key or the
file (exit status 2); ``HYDRA_FULL_ERROR=1`` shows the traceback instead.
"""

import logging
import os
import sys

import hydra
from omegaconf import DictConfig

import lbcx.config  # noqa: F401  registers the config schema (lbcx_schema) with Hydra before composing

log = logging.getLogger("lbcx")


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    from lbcx import tracking
    from lbcx.app import run
    from lbcx.config import ConfigError
    from lbcx.inputs import DataError
    from lbcx.resources import threads

    # The store as the launching shell named it: a relative sqlite path is the launch folder's, also in
    # a Ray task running in the folder `ray start` ran in (hydra/launcher=ray).
    cfg.mlflow.tracking_uri = tracking.absolute_store(cfg.mlflow.tracking_uri, HydraConfig.get().runtime.cwd)
    try:
        with threads.registered():  # plain runs started side by side split the cores (threads=null)
            table = run(cfg)
    except (ConfigError, DataError) as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        log.error("%s", err)
        sys.exit(2)
    if len(table):  # a job outside the experiment's grid has no row
        import pandas as pd

        with pd.option_context("display.width", 160, "display.max_columns", 20):
            print(table.drop(columns="run_id").round(4).to_string(index=False, na_rep=""))


if __name__ == "__main__":
    main()
