# Exogenous inputs generated from pvlib's TMY3 file of Greensboro NC (the default climate).
name: greensboro
dir: ${oc.env:LBCX_DATA_DIR,null}
tmy_file: 723170TYA.CSV
exogenous_csv: null
