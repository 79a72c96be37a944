"""The Python binding (infer/python/posemend) against the command-line tool and the C ABI's
contract (infer/posemend.h): models and streams on numpy arrays, options, errors, where the
library is found, and the installed package. Run by ctest (tests/CMakeLists.txt: Python.binding)."""
import os
import subprocess
import sys
import unittest

import support
from support import np

if np is not None:
    import posemend

FILTERS = ("none", "sg-causal", "one-euro")


def setUpModule():
    global TMP, MODELS, FRAMES
    if np is None or support.h5py is None:
        return  # every test below skips, saying which module is missing
    TMP = support.TempDir("python")
    MODELS = support.make_models(TMP)
    FRAMES = support.walking_frames(TMP)


def tearDownModule():
    if "TMP" in globals():
        TMP.remove()


def cli_stream(model, frames, **options):
    lines = support.run(["stream", "--model", model] + support.cli_options(options), stdin=support.stream_lines(frames))
    return np.array([[float(v) for v in line.split(",")] for line in lines.splitlines()]).reshape(-1, 17, 8)


def cli_denoise(model, frames, **options):
    support.write_pose_csv(TMP.join("in.csv"), frames)
    support.run(["denoise", "--model", model, TMP.join("in.csv"), "--out", TMP.join("out.csv")] + support.cli_options(options))
    return support.read_pose_csv(TMP.join("out.csv"))


def binding_stream(model, frames, **options):
    with posemend.Stream(model, **options) as s:
        return np.stack([s.push(f) for f in frames])


@support.needs_numpy
@support.needs_h5py
class AgainstTheCommandLine(unittest.TestCase):
    """The same frames and model through the binding and through `posemend stream` / `denoise`."""

    def test_stream_equals_posemend_stream(self):
        for name in MODELS:
            with posemend.Model(MODELS[name][0]) as model:
                # {}: both defaults, the model's own filter (ABI 8; sg-causal for the paper's model).
                for options in [{"filter": f} for f in FILTERS] + [{}, {"filter": "one-euro", "convention": "unity", "fps": 60},
                                                                    {"filter": "none", "apply": "occluded"}]:
                    with self.subTest(model=name, **options):
                        frames = support.mirror(FRAMES) if options.get("convention") == "unity" else FRAMES
                        got = binding_stream(model, frames, **options)
                        worst = support.assert_close(self, got, cli_stream(MODELS[name][0], frames, **options), what="stream")
                        print(f"stream {name} {options}: {worst:.3g} at most from posemend stream", file=sys.stderr)

    def test_bodies_equal_posemend_stream_with_body_ids(self):
        backwards = FRAMES[::-1].copy()
        text = "".join(f"body={b},{line}\n" for a_line, b_line in zip(support.stream_lines(FRAMES).splitlines(),
                                                                    support.stream_lines(backwards).splitlines())
                       for b, line in ((3, a_line), (9, b_line)))
        out = support.run(["stream", "--model", MODELS["live"][0]], stdin=text).splitlines()
        self.assertEqual([line.split(",", 1)[0] for line in out[:2]], ["body=3", "body=9"])
        cli = np.array([[float(v) for v in line.split(",")[1:]] for line in out]).reshape(-1, 2, 17, 8)
        with posemend.Model(MODELS["live"][0]) as model, posemend.Stream(model) as s:
            got = np.stack([np.stack([s.push(a, body=3), s.push(b, body=9)]) for a, b in zip(FRAMES, backwards)])
        worst = support.assert_close(self, got, cli, what="bodies")
        print(f"stream bodies: {worst:.3g} at most from posemend stream", file=sys.stderr)

    def test_denoise_equals_posemend_denoise(self):
        for name in MODELS:
            with posemend.Model(MODELS[name][0]) as model:
                for options in [{"filter": f} for f in FILTERS + ("sg",)] + [{"filter": "sg", "sg_window": 9, "sg_order": 3},
                                                                             {"filter": "none", "apply": "low-confidence", "apply_threshold": 0.7}]:
                    with self.subTest(model=name, **options):
                        got = model.denoise(FRAMES, **options)
                        want = cli_denoise(MODELS[name][0], FRAMES, **options)
                        worst = support.assert_close(self, got, want, digits=9, what="denoise")
                        print(f"denoise {name} {options}: {worst:.3g} at most from posemend denoise", file=sys.stderr)


@support.needs_numpy
@support.needs_h5py
class Semantics(unittest.TestCase):
    """What infer/posemend.h promises, seen from Python."""

    def setUp(self):
        self.model = posemend.Model(MODELS["live"][0])
        self.paper = posemend.Model(MODELS["paper"][0])

    def tearDown(self):
        self.model.close()
        self.paper.close()

    def test_the_model_describes_its_formulation(self):
        self.assertEqual((self.paper.input_count, self.paper.output_count, self.paper.window, self.paper.is_residual), (112, 112, 1, False))
        self.assertEqual((self.model.input_count, self.model.output_count, self.model.window, self.model.is_residual), (512, 112, 4, True))
        self.assertEqual((self.model.fps, self.model.lookahead), (30.0, 0))
        self.assertEqual((self.paper.hold, self.model.hold), ("value", "bone"))
        self.assertEqual((self.paper.projects_bones, self.model.projects_bones), (False, True))
        # The model's own filter, what filter="model" (the default) runs (ABI 8).
        self.assertEqual(self.model.filter, {"filter": "one-euro", "one_euro_min_cutoff_hz": 4.0, "one_euro_beta": 64.0, "one_euro_d_cutoff_hz": 1.0})
        self.assertEqual(self.paper.filter, {"filter": "sg-causal", "sg_window": 7, "sg_order": 2})
        self.assertEqual(posemend.joint_names()[:2], ("waist", "torso"))
        self.assertGreaterEqual(posemend.load_library().posemend_abi_version(), posemend.ABI_VERSION)

    def test_outputs_are_float32_of_the_input_shape_with_confidence_one(self):
        out = self.model.denoise(FRAMES.astype(np.float64))
        self.assertEqual((out.dtype, out.shape), (np.float32, FRAMES.shape))
        self.assertTrue(np.all(out[..., 7] == 1) and np.all(np.isfinite(out)))
        self.assertEqual(self.model.denoise(FRAMES[:0]).shape, (0, 17, 8))

    def test_the_structured_form_gives_the_same_numbers(self):
        structured = FRAMES.reshape(-1).view(posemend.JOINT_DTYPE).reshape(FRAMES.shape[:2])
        self.assertEqual(structured["position"].shape, (len(FRAMES), 17, 3))
        out = self.model.denoise(structured, filter="sg")
        self.assertEqual((out.dtype, out.shape), (posemend.JOINT_DTYPE, FRAMES.shape[:2]))
        plain = self.model.denoise(FRAMES, filter="sg")
        np.testing.assert_array_equal(out["position"], plain[..., :3])  # the same call on the same bytes
        with posemend.Stream(self.model) as s:
            self.assertEqual(s.push(structured[0]).dtype, posemend.JOINT_DTYPE)

    def test_unity_is_the_mirror_of_native(self):
        native = self.model.denoise(FRAMES, filter="one-euro")
        support.assert_close(self, self.model.denoise(support.mirror(FRAMES), filter="one-euro", convention="unity"),
                             support.mirror(native), what="unity")

    def test_apply_occluded_keeps_tracked_joints(self):
        out = self.model.denoise(FRAMES, filter="none", apply="occluded")
        tracked = FRAMES[..., 7] > 0
        # Kept through the float32 features (waist-relative, scaled): each of a joint's 3 features
        # rounds by 2^-24 of their norm, |p - waist| after decoding, then the output to float32.
        offset = np.linalg.norm(FRAMES[..., :3] - FRAMES[:, :1, :3], axis=-1, keepdims=True)
        tolerance = np.sqrt(3) * 2.0 ** -24 * offset + np.spacing(np.abs(FRAMES[..., :3]))
        error = np.abs(out[..., :3].astype(np.float64) - FRAMES[..., :3])
        self.assertLessEqual(np.max((error - tolerance)[tracked]), 0, f"tracked joints moved by {error[tracked].max():.3g} m")
        self.assertGreater(np.abs(out[..., :3][~tracked] - FRAMES[..., :3][~tracked]).max(), 1e-3, "occluded joints are estimated")

    def test_int8_weights_stay_near_fp32(self):
        # posemend_model_open_precision (ABI 6): the same frames through int8 weights (one scale
        # per output row) move by more than float rounding and by less than 2 cm.
        # w8a8 (ABI 9): int8 activations too; near fp32 as well, and not int8's output.
        fp32 = self.model.denoise(FRAMES, filter="none")[..., :3]
        outputs = {}
        for name in ("int8", "w8a8"):
            with posemend.Model(MODELS["live"][0], precision=name) as q:
                self.assertEqual(q.precision, name)
                outputs[name] = q.denoise(FRAMES, filter="none")[..., :3]
            diff = np.abs(outputs[name] - fp32).max()
            self.assertGreater(diff, 1e-6, name)
            self.assertLess(diff, 0.02, name)
        self.assertGreater(np.abs(outputs["w8a8"] - outputs["int8"]).max(), 1e-7)
        with self.assertRaisesRegex(ValueError, "precision 'int4', expected one of fp32, fp16, bf16, int8, w8a8"):
            posemend.Model(MODELS["live"][0], precision="int4")

    def test_reset_starts_afresh_and_a_closed_model_leaves_its_streams_working(self):
        s = posemend.Stream(self.model, filter="sg-causal")
        first = [s.push(f) for f in FRAMES[:10]]
        s.reset()
        self.model.close()
        again = [s.push(f) for f in FRAMES[:10]]
        np.testing.assert_array_equal(np.stack(first), np.stack(again))  # one code path, the same state
        s.close()
        with self.assertRaisesRegex(ValueError, "closed"):
            s.push(FRAMES[0])

    def test_run_inputs_is_row_wise(self):
        rows = np.random.default_rng(1).normal(0, 0.3, size=(6, 512)).astype(np.float32)
        out = self.model.run_inputs(rows)
        self.assertEqual((out.dtype, out.shape), (np.float32, (6, 112)))
        one = np.concatenate([self.model.run_inputs(rows[i:i + 1]) for i in range(6)])
        # Batched and single rows may take different GEMM kernels: float32 accumulation error.
        np.testing.assert_allclose(out, one, rtol=1e-5, atol=1e-6)
        self.assertEqual(self.paper.run_inputs(np.zeros((0, 112))).shape, (0, 112))


@support.needs_numpy
@support.needs_h5py
class Errors(unittest.TestCase):
    def setUp(self):
        self.model = posemend.Model(MODELS["paper"][0])

    def tearDown(self):
        self.model.close()

    def test_wrong_shapes_name_the_argument_and_the_shape(self):
        with self.assertRaisesRegex(ValueError, r"frames: expected of shape \(N, 17, 8\).*got \(40, 17, 7\)"):
            self.model.denoise(FRAMES[..., :7])
        with self.assertRaisesRegex(ValueError, r"frame: expected of shape \(17, 8\).*got \(16, 8\)"):
            posemend.Stream(self.model).push(FRAMES[0, :16])
        with self.assertRaisesRegex(ValueError, r"rows: expected shape \(N, 112\) \(this model's input_count\), got \(3, 111\)"):
            self.model.run_inputs(np.zeros((3, 111)))
        with self.assertRaisesRegex(ValueError, "frames: expected real numbers"):
            self.model.denoise(np.full((1, 17, 8), "x"))

    def test_options_are_checked_by_name_and_value(self):
        with self.assertRaisesRegex(TypeError, "unknown option 'filtr' \\(did you mean filter\\?\\)"):
            self.model.denoise(FRAMES, filtr="sg")
        with self.assertRaisesRegex(TypeError, "unknown option 'bogus'"):
            posemend.Stream(self.model, bogus=1)
        with self.assertRaisesRegex(ValueError, "option filter='median': expected one of none, sg-causal, one-euro, sg, model"):
            self.model.denoise(FRAMES, filter="median")
        with self.assertRaisesRegex(TypeError, "option sg_window=7.5: expected an integer"):
            self.model.denoise(FRAMES, sg_window=7.5)
        with self.assertRaises(posemend.Error) as e:  # the library's own check
            self.model.denoise(FRAMES, filter="sg", sg_window=4)
        self.assertEqual(e.exception.status_name, "POSEMEND_ERROR_INVALID_ARGUMENT")
        self.assertIn("sg_window", e.exception.message)

    def test_bad_files_raise_the_library_error(self):
        with self.assertRaises(posemend.Error) as e:
            posemend.Model(TMP.join("missing.pmd"))
        self.assertEqual((e.exception.status, e.exception.status_name), (3, "POSEMEND_ERROR_FILE"))
        self.assertIn("missing.pmd", str(e.exception))
        with self.assertRaisesRegex(posemend.Error, "POSEMEND_ERROR_FILE: .*posemend export"):
            posemend.Model(MODELS["paper"][1])  # the HDF5 model file, not the artifact

    def test_non_finite_input_is_refused_and_the_stream_is_unchanged(self):
        bad = FRAMES[3].copy()
        bad[4, 1] = np.nan
        with self.assertRaises(posemend.Error) as e:
            self.model.denoise(np.concatenate([FRAMES[:3], bad[None]]))
        self.assertEqual(e.exception.status_name, "POSEMEND_ERROR_INVALID_ARGUMENT")
        with posemend.Stream(self.model, filter="one-euro") as s:
            want = binding_stream(self.model, FRAMES[:6], filter="one-euro")
            got = [s.push(f) for f in FRAMES[:3]]
            with self.assertRaisesRegex(posemend.Error, "POSEMEND_ERROR_INVALID_ARGUMENT"):
                s.push(bad)
            got += [s.push(f) for f in FRAMES[3:6]]
            np.testing.assert_array_equal(np.stack(got), want)

    def test_bodies_keep_their_own_state_and_are_bounded(self):
        backwards = FRAMES[::-1].copy()
        want_a, want_b = binding_stream(self.model, FRAMES), binding_stream(self.model, backwards)
        with posemend.Stream(self.model) as s:
            got_a, got_b = [], []
            for a, b in zip(FRAMES, backwards):  # one library code path for both: equal, not close
                got_a.append(s.push(a, body=7))
                got_b.append(s.push(b))  # body 0
            np.testing.assert_array_equal(np.stack(got_a), want_a)
            np.testing.assert_array_equal(np.stack(got_b), want_b)
            self.assertEqual(s.body_count, 2)
            s.set_body_limits(max_bodies=2, timeout_frames=0)
            with self.assertRaises(posemend.Error) as e:
                s.push(FRAMES[0], body=np.uint32(4000000000))
            self.assertEqual(e.exception.status_name, "POSEMEND_ERROR_LIMIT")
            self.assertIn("body 4000000000 refused: 2 bodies are live", e.exception.message)
            self.assertEqual((s.remove_body(7), s.remove_body(7)), (True, False))
            np.testing.assert_array_equal(s.push(FRAMES[0], body=4000000000), want_a[0])  # a new body starts afresh
            for bad in (-1, 2 ** 32, 1.0, "3", True):
                with self.assertRaisesRegex(ValueError, r"body: expected an integer in \[0, 4294967295\]"):
                    s.push(FRAMES[0], body=bad)
            with self.assertRaisesRegex(posemend.Error, "POSEMEND_ERROR_INVALID_ARGUMENT: .*max_bodies is 0"):
                s.set_body_limits(max_bodies=0)
            s.reset()
            self.assertEqual(s.body_count, 0)

    def test_a_closed_model_is_a_value_error(self):
        self.model.close()
        with self.assertRaisesRegex(ValueError, "paper.pmd is closed"):
            self.model.denoise(FRAMES)


def _python(code, env):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False)


@support.needs_numpy
@support.needs_h5py
class Location(unittest.TestCase):
    """Where the library is found: explicit path, $POSEMEND_LIBRARY, installed, build tree."""

    def test_a_second_library_is_refused_and_a_missing_one_named(self):
        posemend.load_library(os.environ.get("POSEMEND_LIBRARY") or posemend.library_path())
        with self.assertRaisesRegex(OSError, "already loaded from"):
            posemend.load_library(TMP.join("other.so"))
        env = dict(os.environ, POSEMEND_LIBRARY=TMP.join("nowhere.so"), PYTHONPATH=os.path.join(support.SOURCE_DIR, "infer", "python"))
        r = _python("import posemend\ntry:\n  posemend.Model('m.pmd')\nexcept OSError as e:\n  print(e)", env)
        self.assertIn("libposemend not found; looked at " + TMP.join("nowhere.so"), r.stdout, r.stderr)

    @unittest.skipUnless(os.environ.get("POSEMEND_LIBRARY") and os.environ.get("POSEMEND_BUILD_DIR"),
                         "POSEMEND_LIBRARY and POSEMEND_BUILD_DIR not given (ctest gives them)")
    def test_an_explicit_path_comes_first_then_the_environment_then_the_build_tree(self):
        source = dict(os.environ, PYTHONPATH=os.path.join(support.SOURCE_DIR, "infer", "python"))
        library = os.path.realpath(os.environ["POSEMEND_LIBRARY"])
        explicit = _python(f"import posemend, os\nposemend.load_library({library!r})\nprint(posemend.library_path())",
                           dict(source, POSEMEND_LIBRARY=TMP.join("nowhere.so")))
        self.assertEqual(explicit.stdout.strip(), library, explicit.stderr)
        build = {k: v for k, v in source.items() if k != "POSEMEND_LIBRARY"}
        found = _python("import posemend\nprint(posemend.library_path())", build)
        self.assertEqual(found.stdout.strip(), os.path.join(os.environ["POSEMEND_BUILD_DIR"], "infer", "capi", "libposemend.so.0"),
                         found.stderr)

    @unittest.skipUnless(os.environ.get("POSEMEND_CMAKE_COMMAND") and os.environ.get("POSEMEND_BUILD_DIR"),
                         "POSEMEND_CMAKE_COMMAND and POSEMEND_BUILD_DIR not given (ctest gives them)")
    def test_the_installed_package_finds_the_installed_library(self):
        prefix = TMP.join("prefix")
        subprocess.run([os.environ["POSEMEND_CMAKE_COMMAND"], "--install", os.environ["POSEMEND_BUILD_DIR"], "--prefix", prefix],
                       check=True, capture_output=True)
        env = {k: v for k, v in os.environ.items() if k not in ("POSEMEND_LIBRARY", "POSEMEND_BUILD_DIR")}
        env.update(PYTHONPATH=os.path.join(prefix, "lib", "python3", "dist-packages"), PYTHONDONTWRITEBYTECODE="1")
        code = ("import posemend, numpy\nprint(posemend.__file__)\nprint(posemend.library_path())\n"
                f"print(posemend.Model({MODELS['live'][0]!r}).denoise(numpy.load({TMP.join('frames.npy')!r})).shape)")
        np.save(TMP.join("frames.npy"), FRAMES)
        r = _python(code, env)
        self.assertEqual(r.returncode, 0, r.stderr)
        package, library, shape = r.stdout.splitlines()
        self.assertTrue(package.startswith(prefix + "/lib/python3/dist-packages/posemend/"), package)
        self.assertTrue(library.startswith(prefix + "/lib"), library)
        self.assertEqual(shape, str(FRAMES.shape))


if __name__ == "__main__":
    unittest.main()
