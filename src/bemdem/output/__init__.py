"""Writers of a run's results: summary JSON, probe CSV, VTK for ParaView, PNG figures."""

from bemdem.output.tables import write_json, write_probes_csv
from bemdem.output.vtk import write_boundary_vtk, write_field_vtk, write_pvd

__all__ = ["write_json", "write_probes_csv", "write_boundary_vtk", "write_field_vtk",
           "write_pvd"]
