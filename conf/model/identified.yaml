# Commissioning: the building runs under its existing controller (operator) on its first `days`
# training days (null: all), its zone temperatures read by the plant's sensors (plant.sensor_k);
# the model is identified from that data and every controller plans or trains on it.  OPT stays
# on the true plant.  python run.py model=identified plant=perturbed plant.sensor_k=0.2 model.days=7
_target_: lbcx.identify.protocol.Identified
name: identified
operator: rbc
days: null
method: output_error
