"""posemend.read_prepared against files `posemend prepare` and the synthetic writer
(tests/support/synthetic_prepared.py) make, and the refusals it shares with the C++ reader
(train/dataset.cpp). Run by ctest (tests/CMakeLists.txt: Python.prepared)."""
import os
import re
import sys
import unittest

import support
from support import np

if np is not None:
    import posemend


def small_cmu(cmu, tmp):
    """A CMU folder of links to real trials: subject 02 (two takes) and 16 (one take, held out)."""
    for subject, takes in (("02", ("02_01", "02_02")), ("16", ("16_01",))):
        os.makedirs(tmp.join("cmu", "subjects", subject))
        for name in (subject + ".asf",) + tuple(t + ".amc" for t in takes):
            os.symlink(os.path.join(cmu, "subjects", subject, name), tmp.join("cmu", "subjects", subject, name))
    return tmp.join("cmu")


@support.needs_numpy
@support.needs_h5py
class ReadPrepared(unittest.TestCase):
    def setUp(self):
        import synthetic_prepared
        self.tmp = support.TempDir("prepared")
        self.synthetic = self.tmp.join("synthetic.h5")
        synthetic_prepared.write(self.synthetic, sequences=5, frames=8)

    def tearDown(self):
        self.tmp.remove()

    def test_the_synthetic_file_reads_as_written(self):
        import synthetic_prepared
        p = posemend.read_prepared(self.synthetic)
        self.assertEqual((p.row_count, p.fps), (40, 30.0))
        self.assertEqual(sorted(p.features), ["both", "clean", "displacements", "occlusions"])
        np.testing.assert_array_equal(p.features["clean"], synthetic_prepared.clean_features(5, 8))
        self.assertEqual(p.sequences["name"], ["t0", "t1", "t2", "t3", "t4"])
        self.assertEqual(p.rows["occluded"].dtype, np.uint16)
        self.assertEqual(p.attributes["scale_mode"], "first-frame")

    def test_a_file_the_cpp_reader_refuses_is_refused_with_its_words(self):
        import h5py
        for key, value, text in (("format", "posemend-model", 'attribute \'format\' is not "posemend-prepared"'),
                                 ("format_version", np.int64(2), "format_version' is 2; this reader supports version 1")):
            with self.subTest(key=key):
                path = self.tmp.join(key + ".h5")
                synthetic_prepared_copy(self.synthetic, path)
                with h5py.File(path, "a") as f:
                    f.attrs[key] = value
                with self.assertRaises(ValueError) as e:
                    posemend.read_prepared(path)
                self.assertIn(path + ": error: ", str(e.exception))
                self.assertIn(text, str(e.exception))
                # posemend train refuses the same file before training.
                with open(self.tmp.join("train.json"), "w") as f:
                    f.write("{}")
                out = support.run(["train", "--config", self.tmp.join("train.json"), "--data", path, "--out", self.tmp.join("run")], expect=1)
                self.assertIn(path + ": error: ", out)
                self.assertIn(text.split(";")[0] if key == "format" else "format version 2 is not supported", out)
        with h5py.File(self.tmp.join("short.h5"), "w") as f:
            pass
        with self.assertRaisesRegex(ValueError, "not a prepared posemend dataset"):
            posemend.read_prepared(self.tmp.join("short.h5"))

    def test_inconsistent_rows_name_the_object(self):
        import h5py
        path = self.tmp.join("rows.h5")
        synthetic_prepared_copy(self.synthetic, path)
        with h5py.File(path, "a") as f:
            del f["rows/frame"]
            f["rows/frame"] = np.zeros(39, dtype=np.int32)
        with self.assertRaisesRegex(ValueError, r"object '/rows/frame': 39 entries, expected one per row \(40\)"):
            posemend.read_prepared(path)

    def test_missing_file_and_missing_h5py(self):
        with self.assertRaisesRegex(FileNotFoundError, "nothing.h5: error: no such file"):
            posemend.read_prepared(self.tmp.join("nothing.h5"))
        saved = sys.modules.get("h5py")
        sys.modules["h5py"] = None  # what `import h5py` meets when it is not installed
        try:
            with self.assertRaisesRegex(ImportError, "needs h5py \\(Debian: apt-get install python3-h5py"):
                posemend.read_prepared(self.synthetic)
        finally:
            sys.modules["h5py"] = saved

    def test_a_file_posemend_prepare_wrote(self):
        cmu = os.path.join(os.environ.get("POSEMEND_SHARED", os.path.join(support.SOURCE_DIR, "..", "shared")), "data", "cmu")
        if not os.path.isdir(os.path.join(cmu, "subjects")):
            self.skipTest(f"{cmu} not found (the shared data set; set POSEMEND_SHARED)")
        out = self.tmp.join("cmu.h5")
        summary = support.run(["prepare", "--cmu", small_cmu(cmu, self.tmp), "--out", out])
        rows, test_rows = re.search(r"rows +(\d+) at 30 Hz \(from 963 source frames\); (\d+) test rows", summary).groups()
        p = posemend.read_prepared(out)
        self.assertEqual((p.row_count, int(p.splits["subject"].sum())), (int(rows), int(test_rows)), summary)
        self.assertEqual(p.sequences["name"], ["02_01", "02_02", "16_01"])
        start, length = p.sequences["start"], p.sequences["length"]
        np.testing.assert_array_equal(start, np.concatenate([[0], np.cumsum(length)[:-1]]))
        self.assertEqual(length.sum(), p.row_count)
        for s in range(3):  # rows in time order, the held-out subject 16's rows are the test split
            np.testing.assert_array_equal(p.rows["frame"][start[s]:start[s] + length[s]], np.arange(length[s]))
            self.assertTrue(np.all(p.splits["subject"][start[s]:start[s] + length[s]] == (s == 2)))
        self.assertEqual(p.rows["waist_rotation"].shape, (p.row_count, 4))
        # Clean features: 16 joints x (tx ty tz qx qy qz qw), unit quaternions on the qw >= 0 side.
        q = p.features["clean"].reshape(-1, 16, 7)[..., 3:]
        np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1, atol=1e-5)
        self.assertGreaterEqual(q[..., 3].min(), 0)
        self.assertEqual(p.attributes["format"], "posemend-prepared")


def synthetic_prepared_copy(source, path):
    with open(source, "rb") as a, open(path, "wb") as b:
        b.write(a.read())


if __name__ == "__main__":
    unittest.main()
