#!/usr/bin/env pvbatch
"""Look at a crnfrac run in ParaView, headless: open RUN.xmf, go to a frame, colour the atoms
by a field, draw the intact bonds (Threshold broken = 0), save a PNG, and optionally write what
ParaView read (time steps, points, cells, the field arrays) as JSON.

  pvbatch tools/paraview-look.py demo_run.xmf --color stress_yy --png stress.png
  pvbatch tools/paraview-look.py demo_run.xmf --color speed --center 90 124 --span 80 --png speed.png
  xvfb-run -a -s -noreset pvbatch tools/paraview-look.py ...   (without a display)

--color: any point array of the run (stress_xx, stress_yy, stress_xy, kinetic_energy) or
'speed' (|velocity|); the run must store it (deck key frame_fields).
"""
import argparse
import json
import sys

from paraview import servermanager
from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetColorTransferFunction, GetScalarBar, Hide,
                             MergeBlocks, Render, SaveScreenshot, Show, Threshold, UpdatePipeline,
                             XDMFReader)
from vtk.numpy_interface import dataset_adapter


def parse():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("xmf", help="the run's XDMF companion (RUN.xmf beside RUN.h5)")
    p.add_argument("--frame", type=int, default=-1, help="frame index (default: the last)")
    p.add_argument("--color", default="stress_yy", help="point array to colour by, or 'speed'")
    p.add_argument("--range", type=float, nargs=2, metavar=("LO", "HI"), help="colour range (default: the data's)")
    p.add_argument("--center", type=float, nargs=2, metavar=("X", "Y"), help="view centre (default: the strip's)")
    p.add_argument("--span", type=float, help="width of the view (default: the whole strip)")
    p.add_argument("--size", type=int, nargs=2, default=[1200, 800], metavar=("W", "H"), help="image size in pixels")
    p.add_argument("--png", help="write the picture here")
    p.add_argument("--json", help="write what ParaView read here: time steps, points, cells, the point arrays")
    return p.parse_args()


def block(xmf, name):
    """A reader of the run's `name` grids only (atoms or bonds): one unstructured grid per frame."""
    reader = XDMFReader(FileNames=[xmf])
    # (ParaView's "XDMF Reader", Xdmf 2: the Xdmf3 readers of ParaView 5.11 crash on these files.)
    reader.GridStatus = [grid for grid in reader.GetProperty("GridInfo")[::2] if grid.split("[")[0] == name]
    return MergeBlocks(Input=reader), list(reader.TimestepValues)


def main():
    args = parse()
    (atoms, times), (bonds, _) = block(args.xmf, "atoms"), block(args.xmf, "bonds")
    frame = args.frame if args.frame >= 0 else len(times) - 1
    if not 0 <= frame < len(times):
        sys.exit(f"paraview-look: --frame {args.frame}: the run has frames 0..{len(times) - 1}")
    time = times[frame]
    for source in (atoms, bonds):
        UpdatePipeline(time=time, proxy=source)
    atom_data = dataset_adapter.WrapDataObject(servermanager.Fetch(atoms))
    bond_data = dataset_adapter.WrapDataObject(servermanager.Fetch(bonds))
    arrays = {name: atom_data.PointData[name] for name in atom_data.PointData.keys()}
    if "velocity" in arrays:
        arrays["speed"] = (arrays["velocity"] ** 2).sum(axis=1) ** 0.5
    if args.color not in arrays:
        sys.exit(f"paraview-look: --color {args.color}: the run stores {sorted(arrays)} (deck key frame_fields)")

    if args.json:
        record = {"time_steps": len(times), "frame": frame, "time": time,
                  "atoms": {"points": atom_data.GetNumberOfPoints(), "cells": atom_data.GetNumberOfCells()},
                  "bonds": {"points": bond_data.GetNumberOfPoints(), "cells": bond_data.GetNumberOfCells(),
                            "broken": int(bond_data.CellData["broken"].sum())},
                  "arrays": {name: values.tolist() for name, values in arrays.items()}}
        with open(args.json, "w") as out:
            json.dump(record, out)

    if args.png:
        view = GetActiveViewOrCreate("RenderView")
        view.ViewSize = args.size
        view.ViewTime = time
        view.OrientationAxesVisibility = 0
        view.Background = [1, 1, 1]
        if hasattr(view, "UseColorPaletteForBackground"):
            view.UseColorPaletteForBackground = 0
        intact = Threshold(Input=bonds, Scalars=["CELLS", "broken"])
        if hasattr(intact, "LowerThreshold"):
            intact.LowerThreshold, intact.UpperThreshold = 0, 0
        else:
            intact.ThresholdRange = [0, 0]
        lines = Show(intact, view)
        lines.SetRepresentationType("Wireframe")
        ColorBy(lines, None)
        lines.AmbientColor = lines.DiffuseColor = [0.75, 0.75, 0.75]
        colored = atoms
        if args.color == "speed":
            from paraview.simple import Calculator
            colored = Calculator(Input=atoms, ResultArrayName="speed", Function="mag(velocity)")
        dots = Show(colored, view)
        dots.SetRepresentationType("Points")
        dots.PointSize = 7 if args.span else 3
        ColorBy(dots, ("POINTS", args.color))
        lut = GetColorTransferFunction(args.color)
        lut.ApplyPreset("Cool to Warm" if args.color.startswith("stress") else "Inferno (matplotlib)", True)
        values = arrays[args.color]
        lo, hi = args.range if args.range else (float(values.min()), float(values.max()))
        lut.RescaleTransferFunction(lo, hi)
        bar = GetScalarBar(lut, view)
        bar.Title = args.color.replace("_", " ")
        bar.ComponentTitle = ""
        bar.TitleColor = bar.LabelColor = [0, 0, 0]
        dots.SetScalarBarVisibility(view, True)
        Render(view)  # the first render resets the camera: place it afterwards
        xmin, xmax, ymin, ymax = atom_data.GetBounds()[:4]
        x, y = args.center if args.center else (0.5 * (xmin + xmax), 0.5 * (ymin + ymax))
        span = args.span or 1.05 * max(xmax - xmin, (ymax - ymin) * args.size[0] / args.size[1])
        view.CameraPosition, view.CameraFocalPoint, view.CameraViewUp = [x, y, 1000], [x, y, 0], [0, 1, 0]
        view.CameraParallelProjection = 1
        view.CameraParallelScale = 0.5 * span * args.size[1] / args.size[0]
        Render(view)
        SaveScreenshot(args.png, view, ImageResolution=args.size, CompressionLevel="9")


if __name__ == "__main__":
    main()
