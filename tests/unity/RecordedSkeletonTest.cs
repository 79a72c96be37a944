// tests/test_unity.cpp's program: the installed package's RecordedSkeleton on a CSV written by
// posemend, every frame pushed through a Posemend.Denoiser of the real library (Unity
// convention). Prints what the test compares with the C++ side.
using System;
using System.Globalization;

static class RecordedSkeletonTest {
  static string F(float v) { return v.ToString("R", CultureInfo.InvariantCulture); }
  static int Main(string[] args) {
    RecordedSkeleton r = RecordedSkeleton.Load(args[1]);
    Posemend.Joint s = r.Frame(0)[5];  // left_shoulder
    Console.WriteLine("frames " + r.FrameCount + " fps " + r.Fps.ToString(CultureInfo.InvariantCulture));
    Console.WriteLine("left_shoulder " + F(s.px) + " " + F(s.py) + " " + F(s.pz) + " " + F(s.confidence));
    var options = Posemend.Options.Default();
    options.convention = (int)Posemend.Convention.Unity;
    using (Posemend.Denoiser d = Posemend.Denoiser.Open(args[0], options)) {
      var output = new Posemend.Joint[Posemend.JointCount];
      for (int f = 0; f < r.FrameCount; ++f) d.Push(r.Frame(f), output);
      Console.WriteLine("pushed " + r.FrameCount + " waist " + F(output[0].px) + " " + F(output[0].py) + " " + F(output[0].pz));
    }
    try {
      RecordedSkeleton.Parse("frame,joint,x,y,z,qx,qy,qz,qw,confidence\n0,hips,0,0,0,0,0,0,1,1\n", "bad.csv");
    } catch (FormatException e) {
      Console.WriteLine("error " + e.Message);
    }
    return 0;
  }
}
