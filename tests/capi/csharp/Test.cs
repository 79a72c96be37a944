// The C# binding's test (tests/test_capi.cpp, CApiCSharp, compiles this with infer/Posemend.cs
// and runs it under Mono with LD_LIBRARY_PATH at libposemend.so):
//   mono Test.exe MODEL.pmd IN.csv OUT.csv
// IN.csv: frame,joint,x,y,z,qx,qy,qz,qw,confidence, one line per joint (17 per frame, in joint
// order), the Unity convention. Streams every frame through a Posemend.Denoiser (sg-causal,
// Unity convention) and writes the denoised frames to OUT.csv in the same format, so that the
// C++ test compares them with StreamDenoiser. Also checks the binding's error paths. Prints
// "csharp ok: N frames" and exits 0 on success.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.IO;
using System.Runtime.InteropServices;

static class Test {
  static int failures = 0;
  static void Check(bool ok, string what) {
    if (!ok) {
      Console.Error.WriteLine("Test.cs: check failed: " + what);
      ++failures;
    }
  }

  // Two bodies in one Denoiser (ABI 5): body 3 gets the recording, body 4000000000 the recording
  // backwards, interleaved; body 3's output equals the single-body run's byte for byte (the same
  // library code on the same frames). Then the cap (Status.Limit) and RemoveBody.
  static void Bodies(Posemend.Model model, Posemend.Options options, List<Posemend.Joint> joints, List<Posemend.Joint> alone) {
    int frames = joints.Count / Posemend.JointCount;
    Posemend.Joint[] input = new Posemend.Joint[Posemend.JointCount], output = new Posemend.Joint[Posemend.JointCount];
    bool equal = true;
    using (Posemend.Denoiser d = new Posemend.Denoiser(model, options)) {
      for (int f = 0; f < frames; ++f) {
        joints.CopyTo(f * Posemend.JointCount, input, 0, Posemend.JointCount);
        d.Push(3, input, output);
        for (int j = 0; j < Posemend.JointCount; ++j) equal = equal && output[j].Equals(alone[f * Posemend.JointCount + j]);
        joints.CopyTo((frames - 1 - f) * Posemend.JointCount, input, 0, Posemend.JointCount);
        d.Push(4000000000u, input, output);
      }
      Check(equal, "body 3 interleaved with another equals the recording alone");
      Check(d.BodyCount == 2, "two bodies live, got " + d.BodyCount);
      d.SetBodyLimits(2, 0);
      try {
        d.Push(5, input, output);
        Check(false, "a third body beyond a cap of 2 throws");
      } catch (Posemend.PosemendException e) {
        Check(e.Status == Posemend.Status.Limit && e.Message.Contains("body 5 refused"), "cap: " + e.Message);
      }
      Check(d.RemoveBody(4000000000u) && !d.RemoveBody(4000000000u), "RemoveBody: true, then false");
      d.Push(5, input, output);
      Check(d.BodyCount == 2, "a freed place takes body 5");
    }
    Console.WriteLine("csharp bodies ok");
  }

  static int Main(string[] args) {
    if (args.Length != 3) {
      Console.Error.WriteLine("usage: Test.exe MODEL.pmd IN.csv OUT.csv");
      return 2;
    }
    CultureInfo inv = CultureInfo.InvariantCulture;
    Check(Posemend.Native.posemend_abi_version() == Posemend.AbiVersion, "ABI version");
    Check(Posemend.Native.posemend_joint_count() == Posemend.JointCount, "joint count");
    Check(Marshal.SizeOf(typeof(Posemend.Joint)) == 32, "sizeof Joint");
    Check(Marshal.SizeOf(typeof(Posemend.Options)) == 64, "sizeof Options");
    for (int j = 0; j < Posemend.JointCount; ++j)
      Check(Marshal.PtrToStringAnsi(Posemend.Native.posemend_joint_name(j)) == Posemend.JointNames[j], "joint name " + j);
    Console.WriteLine("libposemend " + Posemend.Version);

    try {
      Posemend.Model.Open("/nonexistent/model.pmd");
      Check(false, "opening a missing model throws");
    } catch (Posemend.PosemendException e) {
      Check(e.Status == Posemend.Status.File, "missing model: Status.File, got " + e.Status);
      Check(e.Message.Contains("/nonexistent/model.pmd"), "missing model: the message names the file: " + e.Message);
    }

    // The network's weights as int8 (ABI 6): opens and answers the formulation queries.
    using (Posemend.Model q8 = Posemend.Model.Open(args[0], Posemend.Precision.Int8))
      Check(q8.Fps > 0 && q8.OutputCount == 112, "an int8 model opens");
    try {
      Posemend.Model.Open(args[0], (Posemend.Precision)9);
      Check(false, "an unknown precision throws");
    } catch (Posemend.PosemendException e) {
      Check(e.Status == Posemend.Status.InvalidArgument && e.Message.Contains("precision 9"), "unknown precision: " + e.Message);
    }

    // Frames in.
    List<Posemend.Joint> joints = new List<Posemend.Joint>();
    foreach (string line in File.ReadAllLines(args[1])) {
      if (line.Length == 0 || line[0] == '#' || line.StartsWith("frame")) continue;
      string[] c = line.Split(',');
      float[] v = new float[8];
      for (int k = 0; k < 8; ++k) v[k] = float.Parse(c[k + 2], NumberStyles.Float, inv);
      Check(int.Parse(c[1], inv) == joints.Count % Posemend.JointCount, "joint order in " + args[1]);
      joints.Add(new Posemend.Joint(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]));
    }
    int frames = joints.Count / Posemend.JointCount;
    Check(frames > 0 && joints.Count % Posemend.JointCount == 0, "whole frames in " + args[1]);

    Posemend.Options options = Posemend.Options.Default();
    options.filter = (int)Posemend.Filter.SgCausal;
    options.convention = (int)Posemend.Convention.Unity;
    Posemend.Options bad = options;
    bad.sg_window = 4;
    using (Posemend.Model model = Posemend.Model.Open(args[0])) {
      Check(model.Fps > 0, "model fps");
      // The formulation queries (ABI 4); the C++ test checks the printed line against the model.
      int inputs = model.InputCount;
      Posemend.Options own = model.OwnFilter(Posemend.Options.Default());  // what Filter.Model runs (ABI 8)
      Console.WriteLine(string.Format(inv, "model inputs {0} outputs {1} window {2} lookahead {3} residual {4} bone {5} projects {6} filter {7} {8}/{9}", inputs,
                                      model.OutputCount, model.Window, model.Lookahead, model.IsResidual ? 1 : 0,
                                      model.HoldsBone ? 1 : 0, model.ProjectsBones ? 1 : 0, (Posemend.Filter)own.filter,
                                      own.one_euro_min_cutoff_hz, own.one_euro_beta));
      float[] row = new float[2 * inputs], estimate = new float[2 * model.OutputCount];
      for (int k = 0; k < row.Length; ++k) row[k] = 1f;  // residual flags 1: every joint tracked
      model.RunFeatures(row, estimate);
      bool finite = true;
      foreach (float v in estimate) finite = finite && !float.IsNaN(v) && !float.IsInfinity(v);
      Check(finite, "RunFeatures: finite estimates");
      try {
        model.RunFeatures(new float[inputs + 1], estimate);
        Check(false, "RunFeatures with a partial row throws");
      } catch (ArgumentException) {
      }
      Posemend.Status wrong = Posemend.Native.posemend_model_run_inputs(model.Handle, row, (UIntPtr)(inputs + 16), estimate,
                                                                        (UIntPtr)model.OutputCount, (UIntPtr)1);
      Check(wrong == Posemend.Status.InvalidArgument && Posemend.LastError.Contains("takes rows of " + inputs + " inputs"),
            "run_inputs with a wrong width: " + wrong + " " + Posemend.LastError);
      try {
        new Posemend.Denoiser(model, bad);
        Check(false, "an even sg_window throws");
      } catch (Posemend.PosemendException e) {
        Check(e.Status == Posemend.Status.InvalidArgument && e.Message.Contains("sg_window"), "even sg_window: " + e.Message);
      }
      List<Posemend.Joint> alone = new List<Posemend.Joint>();
      using (Posemend.Denoiser denoiser = new Posemend.Denoiser(model, options))
      using (StreamWriter w = new StreamWriter(args[2])) {
        w.WriteLine("frame,joint,x,y,z,qx,qy,qz,qw,confidence");
        Posemend.Joint[] input = new Posemend.Joint[Posemend.JointCount];
        Posemend.Joint[] output = new Posemend.Joint[Posemend.JointCount];
        for (int f = 0; f < frames; ++f) {
          joints.CopyTo(f * Posemend.JointCount, input, 0, Posemend.JointCount);
          denoiser.Push(input, output);
          alone.AddRange(output);
          for (int j = 0; j < Posemend.JointCount; ++j) {
            Posemend.Joint o = output[j];
            Check(!float.IsNaN(o.px) && !float.IsInfinity(o.px) && o.confidence == 1f, "finite output");
            w.WriteLine(string.Format(inv, "{0},{1},{2:R},{3:R},{4:R},{5:R},{6:R},{7:R},{8:R},{9:R}", f, j, o.px, o.py, o.pz,
                                      o.qx, o.qy, o.qz, o.qw, o.confidence));
          }
        }
        try {
          denoiser.Push(new Posemend.Joint[3], output);
          Check(false, "a short frame throws");
        } catch (ArgumentException) {
        }
        input[4].confidence = 2f;
        try {
          denoiser.Push(input, output);
          Check(false, "confidence 2 throws");
        } catch (Posemend.PosemendException e) {
          Check(e.Status == Posemend.Status.InvalidArgument && e.Message.Contains("head"), "confidence 2: " + e.Message);
        }
        denoiser.Reset();
      }
      Bodies(model, options, joints, alone);
    }
    if (failures != 0) {
      Console.Error.WriteLine(failures + " checks failed");
      return 1;
    }
    Console.WriteLine("csharp ok: " + frames + " frames");
    return 0;
  }
}
