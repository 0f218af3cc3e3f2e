"""Reads a ParaView collection (.pvd) and its .vtu files with VTK's own XML reader and prints
them as JSON: what a real VTK reader sees (tests/app/cli_probes.cpp)."""
import json
import os
import sys
import xml.etree.ElementTree as ET

from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

pvd = sys.argv[1]
out = []
for ds in ET.parse(pvd).getroot().iter("DataSet"):
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(os.path.join(os.path.dirname(pvd), ds.get("file")))
    reader.Update()
    grid = reader.GetOutput()
    pd = grid.GetPointData()
    arrays = {}
    for i in range(pd.GetNumberOfArrays()):
        arrays[pd.GetArrayName(i)] = vtk_to_numpy(pd.GetArray(i)).astype(float).ravel().tolist()
    out.append({
        "time": float(ds.get("timestep")),
        "file": ds.get("file"),
        "points": grid.GetNumberOfPoints(),
        "cells": grid.GetNumberOfCells(),
        "cell_type": grid.GetCellType(0) if grid.GetNumberOfCells() else -1,
        "positions": vtk_to_numpy(grid.GetPoints().GetData()).astype(float).ravel().tolist(),
        "arrays": arrays,
    })
print(json.dumps(out))
