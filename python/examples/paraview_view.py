"""Opens a run's agents.xmf in ParaView headlessly, checks one frame against agents.csv when the
folder has one, and saves a picture of the fleet coloured by mode.

    pvbatch python/examples/paraview_view.py RUN_DIR [OUT.png]      (xvfb-run -a pvbatch ... without a display)

Needs Debian's paraview and python3-paraview (not installed by scripts/install-deps.sh: about
440 MB). Exit 1 with one line when the trajectory and the CSV differ.
"""
import csv
import os
import sys

from paraview import servermanager as sm
from paraview.simple import ColorBy, GetActiveViewOrCreate, ResetCamera, SaveScreenshot, Show, XDMFReader
from vtk.numpy_interface import dataset_adapter as dsa

run = sys.argv[1]
out = sys.argv[2] if len(sys.argv) > 2 else os.path.join(run, "paraview_frame.png")
reader = XDMFReader(FileNames=[os.path.join(run, "agents.xmf")])
reader.UpdatePipelineInformation()
times = list(reader.TimestepValues)
t = times[len(times) // 2]
reader.UpdatePipeline(t)
frame = dsa.WrapDataObject(sm.Fetch(reader))
print(f"{len(times)} frames from t = {times[0]:g} to {times[-1]:g} s; {frame.GetNumberOfPoints()} agents; "
      f"fields {', '.join(frame.PointData.keys())}")

table = os.path.join(run, "agents.csv")  # a CSV twin of the run, when there is one
if os.path.exists(table):
    by_id = {int(i): k for k, i in enumerate(frame.PointData["id"])}
    worst = 0.0
    for row in csv.DictReader(open(table)):
        if abs(float(row["t"]) - t) < 1e-9:
            k = by_id[int(row["id"])]
            worst = max(worst, abs(float(row["x"]) - frame.Points[k, 0]), abs(float(row["y"]) - frame.Points[k, 1]))
    print(f"largest position difference from agents.csv at t = {t:g} s: {worst:g} m")
    if worst != 0.0:
        sys.exit(f"paraview_view: agents.xmf and agents.csv differ by {worst:g} m at t = {t:g} s")

view = GetActiveViewOrCreate("RenderView")
view.ViewSize = [800, 600]
view.ViewTime = t
shown = Show(reader, view)
shown.SetRepresentationType("Points")
shown.PointSize = 6
ColorBy(shown, ("POINTS", "mode"))
shown.SetScalarBarVisibility(view, True)
view.InteractionMode = "2D"
ResetCamera(view)
SaveScreenshot(out, view)
print(f"saved {out}")
