"""pvpython script (run by granular_viz.paraview under xvfb-run): render one frame of an XDMF
sidecar in 3D. Spheres (translucent, true radii) coloured by contact count, contacts as tubes whose
radius is proportional to f_n, the periodic cell as a wireframe.

usage: pvpython _pv_render.py FILE.xmf FRAME OUT.png WIDTH HEIGHT [LABEL]
"""
import sys

from paraview.simple import (Calculator, CellDatatoPointData, ColorBy, GetActiveViewOrCreate,
                             GetColorTransferFunction, ExtractSurface, GetScalarBar, Glyph, MergeBlocks, ResetCamera, SaveScreenshot, Show, Text, Tube,
                             XDMFReader, servermanager)


LOADED_MIN = 1e-12  # as granular_viz.network.LOADED_MIN (this script runs in pvpython, apart)


def grid_reader(xmf, kind):
    """A reader restricted to one kind of grid (the legacy reader names them kind, kind[1], ...)."""
    r = XDMFReader(FileNames=[xmf])
    r.UpdatePipelineInformation()
    names = [n for n in r.GetProperty("GridInfo")[::2] if n.split("[")[0] == kind]
    if not names:
        return None
    r.GridStatus = names
    return MergeBlocks(Input=r)


def main(xmf, frame, out, width, height, label):
    r = XDMFReader(FileNames=[xmf])
    r.UpdatePipelineInformation()
    times = list(r.TimestepValues) if r.TimestepValues else [0.0]
    t = times[frame]
    r.UpdatePipeline(t)
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [width, height]
    view.ViewTime = t
    view.Background = [1, 1, 1]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.OrientationAxesVisibility = 1

    parts = grid_reader(xmf, "particles")
    cont = grid_reader(xmf, "contacts")
    cell = grid_reader(xmf, "cell")
    for src in (parts, cont, cell):
        if src is not None:
            src.UpdatePipeline(t)

    # cell wireframe
    if cell is not None:
        d = Show(cell, view)
        d.DiffuseColor = d.AmbientColor = [0.4, 0.4, 0.4]
        d.LineWidth = 2.0
        d.ColorArrayName = [None, ""]

    # particles as spheres of their radius
    if parts is not None:
        g = Glyph(Input=parts, GlyphType="Sphere")
        g.ScaleArray = ["POINTS", "radius"]
        g.ScaleFactor = 2.0  # the sphere source has radius 0.5
        g.GlyphMode = "All Points"
        g.GlyphType.ThetaResolution = 24
        g.GlyphType.PhiResolution = 16
        gd = Show(g, view)
        ColorBy(gd, ("POINTS", "contact_count"))
        lut = GetColorTransferFunction("contact_count")
        lut.ApplyPreset("Viridis (matplotlib)", True)
        lut.RescaleTransferFunction(0.0, 12.0)
        gd.Opacity = 0.12
        _bar(gd, view, lut, "contact count (loaded)")

    # contacts as tubes, radius proportional to the normal force (relative to the mean)
    c = servermanager.Fetch(cont) if cont is not None else None
    if c is not None and c.GetNumberOfCells() > 0:
        fn = c.GetCellData().GetArray("normal_force")
        vals = [fn.GetValue(k) for k in range(fn.GetNumberOfTuples())]
        pos = [v for v in vals if v > LOADED_MIN]
        mean = sum(pos) / len(pos) if pos else 1.0
        pd = CellDatatoPointData(Input=cont)
        pd.PassCellData = 1
        calc = Calculator(Input=pd)
        calc.ResultArrayName = "tube_radius"
        calc.Function = "(normal_force>%r)*min(normal_force/%r*0.06,0.22)" % (LOADED_MIN, mean)  # radii: 0.06 at the mean force, capped
        tube = Tube(Input=ExtractSurface(Input=calc))  # Tube wants polydata
        tube.Scalars = ["POINTS", "tube_radius"]
        tube.VaryRadius = "By Absolute Scalar"
        tube.Radius = 1.0
        tube.NumberofSides = 12
        td = Show(tube, view)
        ColorBy(td, ("CELLS", "normal_force"))
        lut = GetColorTransferFunction("normal_force")
        lut.ApplyPreset("Inferno (matplotlib)", True)
        lut.InvertTransferFunction()
        lut.RescaleTransferFunction(0.0, max(vals) if vals else 1.0)
        _bar(td, view, lut, "normal force")

    txt = Text(Text="%s  frame %d  t = %.4g   tubes: radius proportional to f_n (capped at 0.22)" % (label, frame, t))
    tdisp = Show(txt, view)
    tdisp.FontSize = 12
    tdisp.Color = [0.2, 0.2, 0.2]
    ResetCamera(view)
    cam = view.GetActiveCamera()
    cam.SetViewUp(0, 0, 1)
    fp = cam.GetFocalPoint()
    dist = cam.GetDistance()
    cam.SetPosition(fp[0] + 0.55 * dist, fp[1] - 0.75 * dist, fp[2] + 0.38 * dist)
    ResetCamera(view)
    SaveScreenshot(out, view, ImageResolution=[width, height], TransparentBackground=0)


def _bar(display, view, lut, title):
    display.SetScalarBarVisibility(view, True)
    bar = GetScalarBar(lut, view)
    bar.Title = title
    bar.ComponentTitle = ""
    bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
    bar.TitleFontSize = bar.LabelFontSize = 14
    bar.RangeLabelFormat = "%-#.3g"


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), int(sys.argv[5]),
         sys.argv[6] if len(sys.argv) > 6 else sys.argv[1].split("/")[-1])
