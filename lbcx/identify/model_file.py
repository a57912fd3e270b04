"""The identified model as a file a person can read and edit: YAML, the keys of ``models.p``.

``A``, ``B`` (4 rows x 5 zones), ``C``, ``mean_output``, ``u_neighbor``, ``hvac_parameters``
(1/COP, k1, k2) and ``delta_t`` (h) are what :func:`lbcx.inputs.fetch.load_model` reads, from this
file as from the published pickle; ``identified`` says where the numbers came from (the data,
the method, the standard errors and the fit's RMSE per zone) and is not read back.  Reading is
:func:`lbcx.inputs.fetch.load_model`'s, beside the published pickle's.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lbcx.building.physics import Building


def model_dict(b: Building) -> dict[str, Any]:
    """The ``models.p`` keys of a building, as plain lists and floats."""
    return {"A": list(b.A), "B": [list(r) for r in b.B], "C": list(b.C), "mean_output": list(b.mean_output),
            "u_neighbor": list(b.neighbor), "hvac_parameters": [b.inv_cop, b.k1, b.k2], "delta_t": b.dt_h}


def save_model(path: str | os.PathLike, b: Building, identified: dict[str, Any] | None = None) -> Path:
    """Write ``b``'s ROM (and what it was identified from) to a YAML model file; the path."""
    path = Path(path)
    doc = {**model_dict(b), "identified": _plain(identified or {})}
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ("# A five-zone ROM for lbcx (building.model=<this file>): the keys of the published models.p.\n"
              "# B's rows: outdoor air, supply air (m_z (T_s - T_z)), neighbour, solar gain; one column per zone.\n")
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120))
    return path


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v
