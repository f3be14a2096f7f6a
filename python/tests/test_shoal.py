"""Tests of the shoal Python package, run by ctest (tests/python.cmake): a CSV run and an HDF5 run
of the same scene load into the same data frames, with their parameters and provenance; the
figures are drawn for fleet and single-agent scenes; a folder that is not a run is one clear error."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import shoal  # noqa: E402
from shoal.run import RunError  # noqa: E402

BINARY = os.environ.get("SHOAL_BINARY", "build/bin/shoal")
SOURCE = os.environ.get("SHOAL_SOURCE_DIR", ".")


def run_scene(scene, out, *sets):
    args = [BINARY, "run", os.path.join(SOURCE, "scenes", scene), "--out", out, "--quiet", "--no-plots"]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)


class LoadRun(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shoal_py_")
        common = ("scene.duration=30", "scene.seed=3", "output.every=10")
        cls.csv = os.path.join(cls.tmp, "csv")
        cls.h5 = os.path.join(cls.tmp, "h5")
        run_scene("thesis/predator_q1_49.toml", cls.csv, *common)
        run_scene("thesis/predator_q1_49.toml", cls.h5, *common, "output.format=hdf5", "output.deflate=1")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_csv_and_hdf5_give_the_same_frames(self):
        a = shoal.load_run(self.csv)
        b = shoal.load_run(self.h5)
        self.assertTrue(a.trajectory_file.endswith("agents.csv"))
        self.assertTrue(b.trajectory_file.endswith("agents.h5"))
        self.assertEqual(list(a.agents.columns), list(b.agents.columns))
        self.assertEqual(len(a.agents), 301 * 49)  # 3 frames a step for 100 steps, and t = 0
        pd.testing.assert_frame_equal(a.agents, b.agents, check_dtype=False, check_exact=True)
        np.testing.assert_array_equal(a.frame_times, b.frame_times)
        pd.testing.assert_frame_equal(a.frame(150), b.frame(150), check_dtype=False, check_exact=True)
        self.assertEqual(set(a.agents["mode"].unique()) - {0, 1, 2}, set())

    def test_parameters_and_provenance(self):
        r = shoal.load_run(self.h5)
        self.assertEqual(r.parameters["scene.seed"], 3)
        self.assertEqual(r.parameters["scene.duration"], 30.0)
        self.assertEqual(r.info["seed"], 3)
        self.assertEqual(r.agent_count, 49)
        self.assertEqual(len(r.metrics), 101)  # t = 0 and 100 steps
        self.assertIsNotNone(r.predator)
        with open(os.path.join(SOURCE, "scenes", "thesis", "predator_q1_49.toml")) as f:
            self.assertEqual(r.attributes["scene"], f.read())
        self.assertEqual(r.attributes["seed"], 3)
        self.assertIn("navigation.r_p = 12\n", r.attributes["parameters"])

    def test_fleet_figures(self):
        out = os.path.join(self.tmp, "fig")
        files = shoal.figures.thesis_figures(shoal.load_run(self.h5), out)
        self.assertEqual(sorted(os.path.basename(f) for f in files),
                         ["py_distances.png", "py_modes.png", "py_snapshots.png", "py_trajectories.png"])
        for f in files:
            with open(f, "rb") as png:
                self.assertEqual(png.read(8), b"\x89PNG\r\n\x1a\n")
            self.assertGreater(os.path.getsize(f), 10000)

    def test_schema_describes_every_file(self):
        # run.json's schema names the columns of every file in order, with the units agents.h5 carries.
        for path in (self.csv, self.h5):
            r = shoal.load_run(path)
            names = [c["name"] for c in r.schema["agents"] if not c.get("only_with")]
            self.assertEqual(list(r.agents.columns), names)
            self.assertEqual(list(r.metrics.columns), [c["name"] for c in r.schema["metrics"]])
            self.assertEqual(list(r.predator.columns), [c["name"] for c in r.schema["predator"]])
            self.assertEqual(r.units["u2"], "rad/s")
        import h5py
        r = shoal.load_run(self.h5)
        with h5py.File(r.trajectory_file, "r") as f:
            for c in r.schema["agents"]:
                if c["name"] in f:
                    d = f[c["name"]]
                    self.assertEqual(d.attrs["units"].decode(), c["unit"], c["name"])
                    self.assertEqual(d.attrs["description"].decode(), c["description"], c["name"])
                    self.assertEqual(d.dtype, np.dtype(c["type"]), c["name"])
            self.assertEqual(f["mode"].attrs["legend"].decode(),
                             next(c["legend"] for c in r.schema["agents"] if c["name"] == "mode"))

    def test_not_a_run_folder(self):
        with self.assertRaises(RunError) as e:
            shoal.load_run(self.tmp)
        self.assertIn("run.json", str(e.exception))


class Estimates(unittest.TestCase):
    def test_estimate_columns_load_from_csv_and_hdf5(self):
        with tempfile.TemporaryDirectory(prefix="shoal_py_est_") as tmp:
            a, b = os.path.join(tmp, "csv"), os.path.join(tmp, "h5")
            run_scene("thesis/predator_q1_49.toml", a, "scene.duration=3", "output.estimates=true")
            run_scene("thesis/predator_q1_49.toml", b, "scene.duration=3", "output.estimates=true", "output.format=hdf5")
            ra, rb = shoal.load_run(a), shoal.load_run(b)
            self.assertEqual(list(ra.agents.columns)[-4:], ["wf_x", "wf_y", "wp_x", "wp_y"])
            pd.testing.assert_frame_equal(ra.agents, rb.agents, check_dtype=False, check_exact=True)
            err = np.hypot(ra.agents["wf_x"] - 118.0, ra.agents["wf_y"] - 118.0)
            self.assertLess(err.max(), 10.0)


class SingleAgent(unittest.TestCase):
    def test_tracking_figure(self):
        tmp = tempfile.mkdtemp(prefix="shoal_py1_")
        try:
            run_scene("thesis/single_q1.toml", os.path.join(tmp, "q1"), "scene.duration=6")
            r = shoal.load_run(os.path.join(tmp, "q1"))
            self.assertTrue(r.single_agent_scene)
            files = shoal.figures.thesis_figures(r, tmp)
            self.assertEqual([os.path.basename(f) for f in files], ["py_tracking.png"])
        finally:
            shutil.rmtree(tmp)


class Example(unittest.TestCase):
    def test_example_script(self):
        tmp = tempfile.mkdtemp(prefix="shoal_py2_")
        try:
            run_scene("thesis/two_uav.toml", os.path.join(tmp, "two"), "scene.duration=9", "output.format=hdf5")
            script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "thesis_figures.py")
            p = subprocess.run([sys.executable, script, os.path.join(tmp, "two")], capture_output=True, text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("figure: ", p.stdout)
            self.assertTrue(os.path.exists(os.path.join(tmp, "two", "py_snapshots.png")))
        finally:
            shutil.rmtree(tmp)


if __name__ == "__main__":
    unittest.main()
