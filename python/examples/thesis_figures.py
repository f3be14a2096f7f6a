#!/usr/bin/env python3
"""Draws the thesis figures of a finished run with the shoal Python package.

    build/bin/shoal run scenes/thesis/predator_q1_49.toml --set output.format=hdf5
    PYTHONPATH=python python3 python/examples/thesis_figures.py runs/predator_q1_49 [OUT_DIR]
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import shoal  # noqa: E402


def main() -> int:
    if len(sys.argv) not in (2, 3):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    run = shoal.load_run(sys.argv[1])
    out = sys.argv[2] if len(sys.argv) == 3 else sys.argv[1]
    print(f"{run.parameters['scene.name']}: {run.agent_count} agents, seed {run.info['seed']}, "
          f"{len(run.metrics)} metric rows, trajectory {run.trajectory_file}")
    last = run.metrics.iloc[-1]
    print(f"at t = {last['t']:.1f} s: {int(last['forage'])} foraging, {int(last['evade'])} evading, "
          f"{int(last['captured'])} captured; centroid {last['centroid_food_dist']:.2f} m from the food")
    for path in shoal.figures.thesis_figures(run, out):
        print(f"figure: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
