# Your own exogenous inputs (or the paper's original file): a CSV in the upstream schema,
# a 5-minute DatetimeIndex and columns T_oa, Q_solar_1..Q_solar_5 (kW).
# python run.py data=csv data.exogenous_csv=/path/to/exogenous.csv
name: csv
dir: ${oc.env:LBCX_DATA_DIR,null}
# Required: the file (validated on load: columns, NaN, gaps, 5-minute step, enough days).
exogenous_csv: null
