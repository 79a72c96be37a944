// A posemend Kinect17 CSV recording (`posemend convert`, `posemend denoise`: the paper's CSV,
// frame,joint,x,y,z,qx,qy,qz,qw,confidence after an optional `# posemend kinect17 csv v1
// convention=... fps=...` line) loaded as frames of Posemend.Joint, in Unity's convention: a file
// in the native convention (right-handed) is mirrored in x on load, as Posemend.Convention.Unity
// does, so positions and rotations can go to Transforms as they are. No UnityEngine dependency.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.IO;

public sealed class RecordedSkeleton {
  public double Fps { get; private set; }
  public int FrameCount { get { return frames.Count; } }
  readonly List<Posemend.Joint[]> frames = new List<Posemend.Joint[]>();

  // The 17 joints of a frame (Kinect17 order), Unity convention.
  public Posemend.Joint[] Frame(int f) { return frames[f]; }

  public static RecordedSkeleton Load(string path) { return Parse(File.ReadAllText(path), path); }

  // Throws FormatException naming the file and line. A file in a sensor's camera frame (frame=NAME
  // in its comment line) is refused: write it with `posemend convert ... --convention unity`.
  public static RecordedSkeleton Parse(string text, string name) {
    var r = new RecordedSkeleton { Fps = 30 };
    bool mirror = true;  // native unless the comment says unity
    string[] lines = text.Replace("\r\n", "\n").Replace('\r', '\n').Split('\n');
    int i = 0;
    // (Ordinal: a culture-aware StartsWith ignores U+FEFF and would match any line.)
    if (lines.Length > 0 && lines[0].StartsWith("\uFEFF", StringComparison.Ordinal)) lines[0] = lines[0].Substring(1);
    if (lines.Length > 0 && lines[0].StartsWith("#", StringComparison.Ordinal)) {
      foreach (string field in lines[0].Split(' ')) {
        if (field == "convention=unity") mirror = false;
        else if (field.StartsWith("fps=", StringComparison.Ordinal)) r.Fps = Number(field.Substring(4), name, 1);
        else if (field.StartsWith("frame=", StringComparison.Ordinal))
          throw new FormatException(name + ":1: the poses are in the " + field.Substring(6) +
                                    " camera frame; write the file with posemend convert --convention unity");
      }
      ++i;
    }
    if (i >= lines.Length || lines[i] != "frame,joint,x,y,z,qx,qy,qz,qw,confidence")
      throw new FormatException(name + ":" + (i + 1) + ": expected the header frame,joint,x,y,z,qx,qy,qz,qw,confidence");
    for (++i; i < lines.Length; ++i) {
      if (lines[i].Length == 0) continue;
      string[] v = lines[i].Split(',');
      if (v.Length != 10) throw new FormatException(name + ":" + (i + 1) + ": expected 10 comma-separated values");
      int frame = (int)Number(v[0], name, i + 1);
      int joint = Array.IndexOf(Posemend.JointNames, v[1]);
      if (joint < 0) throw new FormatException(name + ":" + (i + 1) + ": unknown joint '" + v[1] + "'");
      if (frame == r.frames.Count) r.frames.Add(new Posemend.Joint[Posemend.JointCount]);
      if (frame != r.frames.Count - 1) throw new FormatException(name + ":" + (i + 1) + ": frames must be consecutive from 0");
      float s = mirror ? -1f : 1f;  // x -> -x; quaternion (x, y, z, w) -> (x, -y, -z, w)
      r.frames[frame][joint] = new Posemend.Joint(s * F(v[2], name, i), F(v[3], name, i), F(v[4], name, i), F(v[5], name, i),
                                                  s * F(v[6], name, i), s * F(v[7], name, i), F(v[8], name, i), F(v[9], name, i));
    }
    if (r.frames.Count == 0) throw new FormatException(name + ": no frames");
    return r;
  }

  static double Number(string s, string name, int line) {
    double d;
    if (!double.TryParse(s, NumberStyles.Float, CultureInfo.InvariantCulture, out d) || double.IsNaN(d) || double.IsInfinity(d))
      throw new FormatException(name + ":" + line + ": '" + s + "' is not a finite number");
    return d;
  }
  static float F(string s, string name, int i) { return (float)Number(s, name, i + 1); }
}
