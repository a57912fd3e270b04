"""lbcx: compare building-HVAC controllers under demand-response programs.

The package follows one direction of flow, config -> data -> scenario ->
controller -> simulator -> metrics -> tracker; see README.md for the tour.
"""

__version__ = "0.1.0"
