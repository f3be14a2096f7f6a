"""shoal: read a shoal run folder into pandas data frames and draw the thesis figures.

    import shoal
    run = shoal.load_run("runs/predator_q1_49")     # agents.csv or agents.h5, metrics, predator
    run.agents          # DataFrame: step, t, id, x, y, theta, u1, u2, xd, ..., mode (one row per agent per frame)
    run.metrics         # DataFrame: one row per navigation step (metrics.csv)
    run.parameters      # dict: every resolved scene key (run.json "parameters")
    run.units           # dict: unit of every agents column (run.json "schema", as every file's columns)
    shoal.figures.snapshots(run)   # thesis figures 6.30-6.51, see shoal.figures

Only numpy, pandas, h5py and matplotlib (Debian's python3-* packages) are needed.
"""
from .run import MODE_NAMES, Run, load_run
from . import figures

__all__ = ["MODE_NAMES", "Run", "load_run", "figures"]
