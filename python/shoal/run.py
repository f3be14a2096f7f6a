"""Loading a run folder written by `shoal run` (CSV or HDF5 trajectories)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pandas as pd

#: Names of the values of the `mode` column (kernels::Mode).
MODE_NAMES = {0: "forage", 1: "evade", 2: "captured"}

#: Per-agent columns of agents.csv / agents.h5, in file order.
AGENT_COLUMNS = ["step", "t", "id", "x", "y", "theta", "u1", "u2", "xd", "yd", "thetad", "vd", "wd",
                 "zx", "zy", "ztheta", "mode"]

#: Units of every column (SI; angles in radians).
UNITS = {"step": "1", "t": "s", "id": "1", "x": "m", "y": "m", "theta": "rad", "u1": "m/s", "u2": "rad/s",
         "xd": "m", "yd": "m", "thetad": "rad", "vd": "m/s", "wd": "rad/s", "zx": "m", "zy": "m",
         "ztheta": "rad", "mode": "1", "wf_x": "m", "wf_y": "m", "wp_x": "m", "wp_y": "m"}

#: Columns written only with output.estimates = true: food and predator estimates w^f, w^p (4.4).
ESTIMATE_COLUMNS = ["wf_x", "wf_y", "wp_x", "wp_y"]


class RunError(Exception):
    """A run folder that cannot be read; the message names the file."""


@dataclass
class Run:
    """One run folder: its data frames and its provenance (run.json)."""

    path: str
    info: dict                       #: run.json as written (version, seed, status, ...)
    parameters: dict                 #: every resolved scene key, "section.key" -> value
    metrics: pd.DataFrame            #: metrics.csv, one row per navigation step
    predator: Optional[pd.DataFrame]  #: predator.csv, or None without a predator
    trajectory_file: Optional[str]   #: agents.csv or agents.h5 (None when not written)
    attributes: dict = field(default_factory=dict)  #: agents.h5 root attributes (scene text, seed, ...)
    _agents: Optional[pd.DataFrame] = None

    @property
    def agents(self) -> pd.DataFrame:
        """Every agent at every written frame, in the layout of agents.csv (loaded on first use)."""
        if self._agents is None:
            if self.trajectory_file is None:
                raise RunError(f"{self.path}: no agents.csv or agents.h5 (output.agents = false)")
            if self.trajectory_file.endswith(".h5"):
                self._agents = _read_h5(self.trajectory_file)
            else:
                self._agents = pd.read_csv(self.trajectory_file, float_precision="round_trip")
                self._agents["mode"] = self._agents["mode"].astype(np.uint8)
        return self._agents

    @property
    def frame_times(self) -> np.ndarray:
        """Times of the written frames, s."""
        if self.trajectory_file and self.trajectory_file.endswith(".h5") and self._agents is None:
            import h5py
            with h5py.File(self.trajectory_file, "r") as f:
                return np.asarray(f["t"][:])
        return np.unique(self.agents["t"].to_numpy())

    def frame(self, index: int) -> pd.DataFrame:
        """One frame (all agents at one instant); reads only that row of agents.h5."""
        if self.trajectory_file and self.trajectory_file.endswith(".h5") and self._agents is None:
            return _read_h5(self.trajectory_file, frames=slice(index, index + 1))
        t = self.frame_times[index]
        return self.agents[self.agents["t"] == t].reset_index(drop=True)

    @property
    def agent_count(self) -> int:
        """Agents in the fleet."""
        return int(self.info.get("agents", 0))

    @property
    def single_agent_scene(self) -> bool:
        """True for the s6.1 tracking scenes (navigation.enabled = false)."""
        return not bool(self.parameters.get("navigation.enabled", True))


def _read_h5(path: str, frames: slice = slice(None)) -> pd.DataFrame:
    import h5py
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise RunError(f"{path}: not a readable HDF5 file ({e})") from e
    with f:
        t = np.asarray(f["t"][frames])
        step = np.asarray(f["step"][frames])
        k, n = len(t), int(f["x"].shape[1])
        data = {"step": np.repeat(step, n), "t": np.repeat(t, n), "id": np.tile(np.arange(n, dtype=np.int64), k)}
        columns = AGENT_COLUMNS + [c for c in ESTIMATE_COLUMNS if c in f]
        for c in columns[3:]:
            data[c] = np.asarray(f[c][frames, :]).reshape(-1)
    return pd.DataFrame(data, columns=columns)


def _h5_attributes(path: str) -> dict:
    import h5py
    out = {}
    with h5py.File(path, "r") as f:
        for k, v in f.attrs.items():
            out[k] = v.decode() if isinstance(v, bytes) else (v.item() if hasattr(v, "item") else v)
    return out


def load_run(path: str) -> Run:
    """Reads the run folder `path` written by `shoal run` (complete, interrupted or failed)."""
    info_path = os.path.join(path, "run.json")
    try:
        with open(info_path) as f:
            info = json.load(f)
    except FileNotFoundError as e:
        raise RunError(f"{info_path}: missing (not a shoal run folder?)") from e
    except json.JSONDecodeError as e:
        raise RunError(f"{info_path}: not valid JSON ({e})") from e
    metrics_path = os.path.join(path, "metrics.csv")
    if not os.path.exists(metrics_path):
        raise RunError(f"{metrics_path}: missing")
    metrics = pd.read_csv(metrics_path, float_precision="round_trip")
    predator_path = os.path.join(path, "predator.csv")
    predator = pd.read_csv(predator_path, float_precision="round_trip") if os.path.exists(predator_path) else None
    trajectory, attributes = None, {}
    for name in ("agents.h5", "agents.csv"):
        if os.path.exists(os.path.join(path, name)):
            trajectory = os.path.join(path, name)
            break
    if trajectory and trajectory.endswith(".h5"):
        attributes = _h5_attributes(trajectory)
    return Run(path=path, info=info, parameters=info.get("parameters", {}), metrics=metrics, predator=predator,
               trajectory_file=trajectory, attributes=attributes)
