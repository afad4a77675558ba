"""Reads a run folder's results.pvd and every VTU file it lists with VTK's own XML reader (the
reader ParaView uses) and prints, as JSON, what VTK read from each: its part and name in the
collection, point and cell counts, the VTK cell types, and each array's length and NaN count with
its least and largest value as IEEE-754 bits (exact through JSON). Exits 1 naming the file when VTK
reports an error or reads an empty grid.

    python read_with_vtk.py RUN/results.pvd
"""
import json
import struct
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def extremes(values):
    """[length, NaN count, least, largest] (the last two over the values that are not NaN, as
    bits; 0 when there are none)."""
    flat = values.astype(float).ravel()
    numbers = flat[~np.isnan(flat)]
    if len(numbers) == 0:
        return [len(flat), len(flat), 0, 0]
    return [len(flat), len(flat) - len(numbers), bits(numbers.min()), bits(numbers.max())]


class Errors:
    """Collects the messages VTK reports (it prints them and reads on otherwise)."""

    def __init__(self):
        self.messages = []

    def __call__(self, caller, event):
        self.messages.append(event)


collection = Path(sys.argv[1])
read = []
for entry in ET.parse(collection).getroot().iter("DataSet"):
    path = collection.parent / entry.get("file")
    reader = vtk.vtkXMLUnstructuredGridReader()
    errors = Errors()
    reader.AddObserver("ErrorEvent", errors)
    reader.SetFileName(str(path))
    reader.Update()
    grid = reader.GetOutput()
    if errors.messages or reader.GetErrorCode() != 0 or grid.GetNumberOfPoints() == 0:
        sys.exit(f"{path}: VTK could not read it (error code {reader.GetErrorCode()}, {errors.messages})")
    arrays = {"points": extremes(vtk_to_numpy(grid.GetPoints().GetData()))}
    for data in (grid.GetPointData(), grid.GetCellData()):
        for i in range(data.GetNumberOfArrays()):
            arrays[data.GetArrayName(i)] = extremes(vtk_to_numpy(data.GetArray(i)))
    read.append({
        "file": entry.get("file"),
        "part": entry.get("part"),
        "name": entry.get("name"),
        "points": grid.GetNumberOfPoints(),
        "cells": grid.GetNumberOfCells(),
        "cell_types": sorted({grid.GetCellType(c) for c in range(grid.GetNumberOfCells())}),
        "arrays": arrays,
    })
print(json.dumps(read))
