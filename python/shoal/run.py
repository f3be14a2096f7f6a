"""Loading a run folder written by `shoal run` (CSV or HDF5 trajectories)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pandas as pd

#: Names of the values of the `mode` column (kernels::Mode; run.json's schema gives the legend too).
MODE_NAMES = {0: "forage", 1: "evade", 2: "captured"}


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
    def schema(self) -> dict:
        """The columns of the run's files as run.json records them ("agents", "predator", "metrics":
        lists of name, type, unit, description; the agents' also "hdf5", "only_with", "legend")."""
        schema = self.info.get("schema")
        if not isinstance(schema, dict) or not isinstance(schema.get("agents"), list):
            raise RunError(f"{os.path.join(self.path, 'run.json')}: no output schema "
                           "(written by a shoal before run.json recorded one)")
        return schema

    @property
    def units(self) -> dict:
        """Unit of every column of agents.csv / agents.h5 (SI; angles in radians), from the schema."""
        return {c["name"]: c["unit"] for c in self.schema["agents"]}

    @property
    def agents(self) -> pd.DataFrame:
        """Every agent at every written frame, in the layout of agents.csv (loaded on first use)."""
        if self._agents is None:
            if self.trajectory_file is None:
                raise RunError(f"{self.path}: no agents.csv or agents.h5 (output.agents = false)")
            if self.trajectory_file.endswith(".h5"):
                self._agents = _read_h5(self.trajectory_file, self.schema["agents"])
            else:
                agents = pd.read_csv(self.trajectory_file, float_precision="round_trip")
                for c in self.schema["agents"]:
                    if c["type"] == "uint8" and c["name"] in agents:
                        agents[c["name"]] = agents[c["name"]].astype(np.uint8)
                self._agents = agents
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
            return _read_h5(self.trajectory_file, self.schema["agents"], frames=slice(index, index + 1))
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


def _read_h5(path: str, columns: list, frames: slice = slice(None)) -> pd.DataFrame:
    """agents.h5 in the layout of agents.csv: the schema's columns in order, each as its "hdf5" entry
    says the file stores it (per frame, per frame and agent, or /id per agent)."""
    import h5py
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise RunError(f"{path}: not a readable HDF5 file ({e})") from e
    with f:
        first = next(c["name"] for c in columns if c["hdf5"] == "frame")
        agent = next(c["name"] for c in columns if c["hdf5"] == "agent")
        k, n = len(f[first][frames]), int(f[agent].shape[1])
        data, names = {}, []
        for c in columns:
            name = c["name"]
            if c.get("only_with") and name not in f:
                continue
            if name not in f:
                raise RunError(f"{path}: no dataset /{name} (not a shoal agents.h5)")
            if c["hdf5"] == "frame":
                data[name] = np.repeat(np.asarray(f[name][frames]), n)
            elif c["hdf5"] == "id":
                data[name] = np.tile(np.asarray(f[name][:]), k)
            else:
                data[name] = np.asarray(f[name][frames, :]).reshape(-1)
            names.append(name)
    return pd.DataFrame(data, columns=names)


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
