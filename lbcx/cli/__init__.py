"""Command-line tools above the library: ``python -m lbcx.cli.NAME`` (``make`` targets call them).

* ``bench``: benchmarks beside the paper's Table 2 (``make bench``);
* ``reports``: the paper's tables and figures from the MLflow store (``make report``);
* ``tune_rbc``: grid-search the RBC schedules on the training days (``make rbc-search``);
* ``check_data``: whether the comfort problem binds on the generated inputs.
"""
