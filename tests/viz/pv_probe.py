"""pvpython probe for the XDMF tests: open each sidecar with the LEGACY reader (XDMFReader) and print
one JSON line per file: time steps, and per step and grid kind the points, cells, cell types, array
names and the first points' coordinates.   usage: pvpython pv_probe.py A.xmf [B.xmf ...]"""
import json
import sys

from paraview import servermanager
from paraview.simple import XDMFReader


def probe(path):
    r = XDMFReader(FileNames=[path])
    r.UpdatePipelineInformation()
    times = list(r.TimestepValues) if r.TimestepValues else []
    steps = []
    for t in times or [None]:
        r.UpdatePipeline(t) if t is not None else r.UpdatePipeline()
        d = servermanager.Fetch(r)
        grids = {}
        it = d.NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            b = it.GetCurrentDataObject()
            md = it.GetCurrentMetaData()
            name = md.Get(d.NAME()).split("[")[0] if md.Has(d.NAME()) else "?"
            n = b.GetNumberOfPoints()
            grids[name] = {
                "points": n,
                "cells": b.GetNumberOfCells(),
                "cell_types": sorted({b.GetCellType(k) for k in range(b.GetNumberOfCells())}),
                "point_arrays": sorted(b.GetPointData().GetArrayName(k) for k in range(b.GetPointData().GetNumberOfArrays())),
                "cell_arrays": sorted(b.GetCellData().GetArrayName(k) for k in range(b.GetCellData().GetNumberOfArrays())),
                "first_points": [list(b.GetPoint(k)) for k in range(min(n, 5))],
            }
            if name == "contacts":
                fn = b.GetCellData().GetArray("normal_force")
                grids[name]["normal_force_sum"] = sum(fn.GetValue(k) for k in range(fn.GetNumberOfTuples()))
            it.GoToNextItem()
        steps.append(grids)
    return {"file": path, "times": times, "steps": steps}


for p in sys.argv[1:]:
    print("PROBE " + json.dumps(probe(p)))
