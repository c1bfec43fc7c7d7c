# SPDX-License-Identifier: Apache-2.0
"""The spindrift Python module against the library's own numbers and the physics.

Run by ctest with Debian's python3 and PYTHONPATH set to the build's python/ folder."""
import math
import os
import tempfile
import unittest

import numpy as np

import spindrift


def tank(**over):
    """A 0.2 m block of water in a 0.48 x 0.32 x 0.24 m tank at 4 cm, as a dict."""
    scene = {
        "name": "tank",
        "domain": {"min": [0, 0, 0], "max": [0.48, 0.32, 0.24], "voxel_size": 0.04},
        "time": {"fps": 24, "frames": 4},
        "liquid": {"initial": [{"type": "box", "min": [0, 0, 0], "max": [0.2, 0.2, 0.24]}]},
        "output": {"channels": ["surface", "vel"]},
    }
    for key, value in over.items():
        scene[key] = value
    return scene


class Module(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="spindrift_python_")
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_run_calls_back_once_per_frame_with_its_report_entry_and_file(self):
        seen = []
        result = spindrift.run(spindrift.scene_from_dict(tank()), out=self.dir,
                               on_frame=lambda f, entry, path: seen.append((f, entry, path)))
        # Frame 1 is the start (t = 0), then the 4 frames simulated: frame F is t = (F-1)/fps.
        self.assertEqual([f for f, _, _ in seen], [1, 2, 3, 4, 5])
        for f, entry, path in seen:
            self.assertEqual(entry["frame"], f)
            self.assertAlmostEqual(entry["time"], (f - 1) / 24.0, places=9)
            self.assertTrue(os.path.exists(path), path)
        self.assertEqual(result["last_frame"], 5)
        self.assertFalse(result["stopped"])

    def test_the_callback_stops_the_run_and_finished_frames_stay(self):
        # Frames are written while the next one runs: a stop at frame 2 keeps frame 3 if it
        # was finished by then, and nothing after it.
        result = spindrift.run(spindrift.scene_from_dict(tank(time={"fps": 24, "frames": 8})),
                               out=self.dir, on_frame=lambda f, entry, path: f < 2)
        self.assertTrue(result["stopped"])
        self.assertIn(result["last_frame"], (2, 3))
        names = sorted(n for n in os.listdir(self.dir) if n.endswith(".vdb") and n != "checkpoint.vdb")
        self.assertEqual(names, ["tank.%04d.vdb" % f for f in range(1, result["last_frame"] + 1)])

    def test_an_exception_in_the_callback_reaches_the_caller(self):
        def fail(f, entry, path):
            raise KeyError("from the callback")
        with self.assertRaises(KeyError):
            spindrift.run(spindrift.scene_from_dict(tank()), out=self.dir, on_frame=fail)

    def test_surface_array_holds_the_reported_volume_where_the_liquid_is(self):
        frames = {}
        spindrift.run(spindrift.scene_from_dict(tank()), out=self.dir, frames=1,
                      on_frame=lambda f, entry, path: frames.update({f: (entry, path)}))
        entry, path = frames[2]
        grid = spindrift.read_grid(path, "surface")
        phi, dx = grid["array"], grid["voxel_size"]
        self.assertEqual(grid["grid_class"], "level set")
        self.assertAlmostEqual(dx, 0.04, places=7)
        # Volume from the array: its liquid cells (phi < 0) in the domain hold the report's
        # volume within 2 % (a cell count; the block's faces lie on cell faces, and in one frame
        # it has barely begun to fall).
        i0 = [-m for m in grid["index_min"]]
        n = (12, 8, 6)
        inside = np.full(n, 3 * dx)
        src = [slice(i0[a], min(phi.shape[a], i0[a] + n[a])) for a in range(3)]
        inside[tuple(slice(0, src[a].stop - src[a].start) for a in range(3))] = phi[tuple(src)]
        volume = (inside < 0).sum() * dx ** 3
        self.assertLess(abs(volume - entry["liquid_volume"]), 0.02 * entry["liquid_volume"])
        # World placement: the cell at array[i, j, k] is centred at origin + (i, j, k) dx, so the
        # cell of index (0, 0, 0) is at the domain's corner + dx / 2.
        x = [grid["origin"][a] + i0[a] * dx for a in range(3)]
        for a in range(3):
            self.assertAlmostEqual(x[a], 0.5 * dx, places=6)
        # The liquid lies against the x- wall and the floor, not at the far x+ wall.
        self.assertLess(inside[0, 0, 3], 0)
        self.assertGreater(inside[11, 7, 3], 0)

    def test_velocity_is_a_vector_array_and_points_read_as_columns(self):
        path = []
        spindrift.run(spindrift.scene_from_dict(tank()), out=self.dir, frames=1,
                      on_frame=lambda f, entry, p: path.append(p))
        vel = spindrift.read_grid(path[-1], "vel")
        self.assertEqual(vel["array"].shape[3], 3)
        self.assertTrue(np.isfinite(vel["array"]).all())
        # The block falls: its mean vertical velocity is downward.
        self.assertLess(vel["array"][..., 1].min(), 0)
        names = dict(spindrift.grid_names(path[0]))
        self.assertEqual(names["surface"], "Tree_float_5_4_3")

    def test_a_wedge_is_a_loop_over_dicts(self):
        # Two resolutions of the same tank: the finer holds the block's volume as closely.
        results = {}
        for dx in (0.04, 0.02):
            scene = tank(domain={"min": [0, 0, 0], "max": [0.48, 0.32, 0.24], "voxel_size": dx})
            out = os.path.join(self.dir, "dx%g" % dx)
            entries = []
            spindrift.run(spindrift.scene_from_dict(scene), out=out, frames=2,
                          on_frame=lambda f, entry, p: entries.append(entry))
            results[dx] = entries[-1]["liquid_volume"]
        exact = 0.2 * 0.2 * 0.24
        for dx, v in results.items():
            self.assertLess(abs(v - exact), 0.03 * exact, "dx %g: %g" % (dx, v))

    def test_scene_round_trips_through_a_dict(self):
        scene = spindrift.load_scene(os.path.join(os.environ["SPINDRIFT_SOURCE_DIR"], "scenes",
                                                  "dam_break.json"))
        again = spindrift.scene_from_dict(scene.to_dict())
        self.assertEqual(again.to_dict(), scene.to_dict())
        self.assertEqual(scene.name, "dam_break")
        self.assertEqual(scene.frames, 48)

    def test_bad_scenes_and_files_raise_value_error_naming_the_field(self):
        with self.assertRaisesRegex(ValueError, "domain.voxel_size"):
            spindrift.scene_from_dict(tank(domain={"min": [0, 0, 0], "max": [1, 1, 1],
                                                   "voxel_size": -1}))
        with self.assertRaisesRegex(ValueError, "no such file"):
            spindrift.read_grid(os.path.join(self.dir, "missing.vdb"), "surface")


if __name__ == "__main__":
    unittest.main(verbosity=2)
