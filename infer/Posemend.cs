// C# binding of libposemend (infer/posemend.h): the P/Invoke declarations (Posemend.Native) and a
// small wrapper (Posemend.Denoiser) that a Unity MonoBehaviour calls. No UnityEngine dependency:
// the file compiles with plain mcs / csc (tests/capi/csharp/Test.cs uses it under Mono).
//
// Using it in Unity:
//   1. Copy libposemend.so (Linux), posemend.dll (Windows) or libposemend.dylib (macOS) into
//      Assets/Plugins/<platform>/ and this file anywhere under Assets/. The library's name for
//      [DllImport] is "posemend".
//   2. Use the Unity convention: Unity is left-handed, and Convention.Unity makes the library
//      mirror x on the way in and on the way out, so Transform positions and rotations go in
//      and come out as they are.
//   3. One Denoiser per sensor, created in Start/OnEnable, pushed from Update (or from the
//      sensor's callback thread: one thread at a time per Denoiser), disposed in
//      OnDestroy/OnDisable. Several skeletons go through one Denoiser as bodies:
//      Push(bodyId, input, output) with the SDK's id (Nuitrack's user id, Azure Kinect's body
//      id) keeps one state per body; RemoveBody(id) when the SDK reports a body lost (a body
//      silent for BodyTimeoutFrames frames of the Denoiser is dropped anyway; at most MaxBodies
//      live, default 16: SetBodyLimits). Push(input, output) is body 0. The model is a deployment artifact (.pmd, written by
//      `posemend export MODEL.h5 --out MODEL.pmd [--precision fp16]`; an .h5 is refused), of any
//      formulation: the paper's one-frame network or the live residual windowed model (a
//      Denoiser keeps the window and holds occluded joints itself). The model file can be
//      shared: open it once with Posemend.Model and pass it to several Denoisers.
//
//   public class DenoisedSkeleton : MonoBehaviour {
//     public string modelPath = "Assets/StreamingAssets/denoiser.pmd";  // posemend export M.h5 --out denoiser.pmd
//     public Transform[] joints = new Transform[17];   // Kinect17 order, Posemend.JointNames
//     Posemend.Model model;
//     Posemend.Denoiser denoiser;
//     readonly Posemend.Joint[] input = new Posemend.Joint[17], output = new Posemend.Joint[17];
//     void Start() {
//       model = Posemend.Model.Open(modelPath);
//       var options = Posemend.Options.Default();
//       // options.filter is Filter.Model by default: the model's own filter (ABI 8).
//       options.convention = (int)Posemend.Convention.Unity;
//       denoiser = new Posemend.Denoiser(model, options);
//     }
//     void Update() {
//       for (int j = 0; j < 17; ++j) {   // from the sensor (here: from the transforms)
//         Vector3 p = joints[j].position; Quaternion q = joints[j].rotation;
//         input[j] = new Posemend.Joint(p.x, p.y, p.z, q.x, q.y, q.z, q.w, 1f);  // 0 = occluded
//       }
//       denoiser.Push(input, output);
//       for (int j = 0; j < 17; ++j) {
//         joints[j].position = new Vector3(output[j].px, output[j].py, output[j].pz);
//         joints[j].rotation = new Quaternion(output[j].qx, output[j].qy, output[j].qz, output[j].qw);
//       }
//     }
//     void OnDestroy() { denoiser?.Dispose(); model?.Dispose(); }
//   }
//
// Errors: every failing call throws Posemend.PosemendException carrying the status and the
// library's message (posemend_last_error, read on the calling thread).
using System;
using System.Runtime.InteropServices;

public static class Posemend {
  public const string Library = "posemend";
  public const int AbiVersion = 9;  // 9: Precision.W8a8; 8: Filter.Model (the default), Model.OwnFilter(); 7: Model.ProjectsBones; 6: Model.Open(path, precision); 5: bodies (Push(bodyId, ..), RemoveBody, SetBodyLimits); 4: any formulation, the model queries, run_inputs
  public const int JointCount = 17;
  public const int FeatureCount = 112;

  public static readonly string[] JointNames = {
      "waist", "torso", "collar", "neck", "head", "left_shoulder", "left_elbow", "left_wrist",
      "right_shoulder", "right_elbow", "right_wrist", "left_hip", "left_knee", "left_ankle",
      "right_hip", "right_knee", "right_ankle"};

  public enum Status {
    Ok = 0, NullArgument = 1, InvalidArgument = 2, File = 3, OutOfMemory = 4, Internal = 5,
    Limit = 6  // a new body beyond the Denoiser's max bodies (ABI 5)
  }
  public enum Filter { None = 0, SgCausal = 1, OneEuro = 2, Sg = 3, Model = 4 }  // Model: the model's own (ABI 8; the default)
  public enum Convention { Native = 0, Unity = 1 }
  public enum Apply { All = 0, Occluded = 1, LowConfidence = 2 }  // options.apply (ABI 3)
  // posemend_precision: the network's weights, converted on open (ABI 6).
  public enum Precision { Fp32 = 0, Fp16 = 1, Bf16 = 2, Int8 = 3, W8a8 = 4 }  // W8a8: ABI 9

  // posemend_joint: position (metres), rotation quaternion (x, y, z, w), confidence (0 = occluded).
  [StructLayout(LayoutKind.Sequential)]
  public struct Joint {
    public float px, py, pz;
    public float qx, qy, qz, qw;
    public float confidence;
    public Joint(float px, float py, float pz, float qx, float qy, float qz, float qw, float confidence) {
      this.px = px; this.py = py; this.pz = pz;
      this.qx = qx; this.qy = qy; this.qz = qz; this.qw = qw;
      this.confidence = confidence;
    }
  }

  // posemend_options (64 bytes). Start from Options.Default().
  [StructLayout(LayoutKind.Sequential)]
  public struct Options {
    public uint struct_size;
    public int filter;
    public int convention;
    public int sg_window;
    public int sg_order;
    public int apply;  // Apply
    public double one_euro_min_cutoff_hz;
    public double one_euro_beta;
    public double one_euro_d_cutoff_hz;
    public double fps;  // of the frames given; 0 = the model's frame rate
    public double apply_threshold;  // Apply.LowConfidence: in (0, 1]
    public static Options Default() {
      Options o;
      Check(Native.posemend_options_default(out o));
      return o;
    }
  }

  public class PosemendException : Exception {
    public readonly Status Status;
    public PosemendException(Status status, string message) : base(status + ": " + message) { Status = status; }
  }

  public static class Native {
    [DllImport(Library)] public static extern IntPtr posemend_version();
    [DllImport(Library)] public static extern int posemend_abi_version();
    [DllImport(Library)] public static extern int posemend_feature_layout_version();
    [DllImport(Library)] public static extern int posemend_feature_count();
    [DllImport(Library)] public static extern int posemend_joint_count();
    [DllImport(Library)] public static extern IntPtr posemend_joint_name(int joint);
    [DllImport(Library)] public static extern IntPtr posemend_last_error();
    [DllImport(Library)] public static extern Status posemend_options_default(out Options options);
    [DllImport(Library)] public static extern Status posemend_model_open([MarshalAs(UnmanagedType.LPStr)] string path, out IntPtr model);
    [DllImport(Library)] public static extern Status posemend_model_open_precision([MarshalAs(UnmanagedType.LPStr)] string path, int precision, out IntPtr model);
    [DllImport(Library)] public static extern void posemend_model_close(IntPtr model);
    [DllImport(Library)] public static extern Status posemend_model_fps(IntPtr model, out double fps);
    [DllImport(Library)] public static extern Status posemend_model_run_features(IntPtr model, [In] float[] input, [Out] float[] output, UIntPtr rows);
    [DllImport(Library)] public static extern Status posemend_model_run_inputs(IntPtr model, [In] float[] input, UIntPtr inputCount, [Out] float[] output, UIntPtr outputCount, UIntPtr rows);
    [DllImport(Library)] public static extern Status posemend_model_input_count(IntPtr model, out int count);
    [DllImport(Library)] public static extern Status posemend_model_output_count(IntPtr model, out int count);
    [DllImport(Library)] public static extern Status posemend_model_window(IntPtr model, out int frames);
    [DllImport(Library)] public static extern Status posemend_model_lookahead(IntPtr model, out int frames);
    [DllImport(Library)] public static extern Status posemend_model_is_residual(IntPtr model, out int residual);
    [DllImport(Library)] public static extern Status posemend_model_hold(IntPtr model, out int hold);
    [DllImport(Library)] public static extern Status posemend_model_projects_bones(IntPtr model, out int projects);
    [DllImport(Library)] public static extern Status posemend_model_filter(IntPtr model, ref Options options);
    [DllImport(Library)] public static extern Status posemend_model_denoise_frames(IntPtr model, [In] Joint[] input, [Out] Joint[] output, UIntPtr frames, ref Options options);
    [DllImport(Library)] public static extern Status posemend_stream_create(IntPtr model, ref Options options, out IntPtr stream);
    [DllImport(Library)] public static extern void posemend_stream_destroy(IntPtr stream);
    [DllImport(Library)] public static extern Status posemend_stream_push(IntPtr stream, [In] Joint[] input, [Out] Joint[] output);
    [DllImport(Library)] public static extern Status posemend_stream_reset(IntPtr stream);
    [DllImport(Library)] public static extern Status posemend_stream_push_body(IntPtr stream, uint bodyId, [In] Joint[] input, [Out] Joint[] output);
    [DllImport(Library)] public static extern Status posemend_stream_remove_body(IntPtr stream, uint bodyId, out int removed);
    [DllImport(Library)] public static extern Status posemend_stream_set_body_limits(IntPtr stream, int maxBodies, long timeoutFrames);
    [DllImport(Library)] public static extern Status posemend_stream_body_count(IntPtr stream, out int count);
  }

  public static string Version { get { return Marshal.PtrToStringAnsi(Native.posemend_version()); } }
  public static string LastError { get { return Marshal.PtrToStringAnsi(Native.posemend_last_error()); } }

  static void Check(Status s) {
    if (s != Status.Ok) throw new PosemendException(s, LastError);
  }

  // An open model file; share one between several Denoisers (it is read-only).
  public sealed class Model : IDisposable {
    IntPtr handle;
    Model(IntPtr h) { handle = h; }
    public static Model Open(string path) { return Open(path, Precision.Fp32); }
    // The network's weights as `precision` for every call on the model (posemend.h,
    // posemend_model_open_precision): Int8 reads a quarter of fp32's bytes per frame.
    public static Model Open(string path, Precision precision) {
      if (Native.posemend_abi_version() != AbiVersion)
        throw new PosemendException(Status.InvalidArgument, "libposemend ABI " + Native.posemend_abi_version() + ", this binding expects " + AbiVersion);
      IntPtr h;
      Check(Native.posemend_model_open_precision(path, (int)precision, out h));
      return new Model(h);
    }
    public IntPtr Handle {
      get {
        if (handle == IntPtr.Zero) throw new ObjectDisposedException("Posemend.Model");
        return handle;
      }
    }
    public double Fps { get { double f; Check(Native.posemend_model_fps(Handle, out f)); return f; } }
    // The formulation (posemend.h documents the input row): InputCount = Window x (112, or 128
    // for a residual model: the frame's features, then 16 visibility flags); OutputCount = 112.
    public int InputCount { get { int n; Check(Native.posemend_model_input_count(Handle, out n)); return n; } }
    public int OutputCount { get { int n; Check(Native.posemend_model_output_count(Handle, out n)); return n; } }
    public int Window { get { int n; Check(Native.posemend_model_window(Handle, out n)); return n; } }
    public int Lookahead { get { int n; Check(Native.posemend_model_lookahead(Handle, out n)); return n; } }
    public bool IsResidual { get { int n; Check(Native.posemend_model_is_residual(Handle, out n)); return n != 0; } }
    // True when an occluded joint's position is held at its offset from its parent (bone).
    public bool HoldsBone { get { int n; Check(Native.posemend_model_hold(Handle, out n)); return n == 1; } }
    // Streams and Denoise project each estimate's bones onto the lengths seen so far (RunFeatures does not).
    public bool ProjectsBones { get { int n; Check(Native.posemend_model_projects_bones(Handle, out n)); return n != 0; } }
    // What Filter.Model runs with this model: the options with filter and that filter's fields set
    // to the model's own filter (or SgCausal when it has none), the rest as `options` has them.
    public Options OwnFilter(Options options) { Check(Native.posemend_model_filter(Handle, ref options)); return options; }
    // rows x InputCount network inputs in, rows x OutputCount estimated features out (for the
    // paper's network: 112 raw features in and out).
    public void RunFeatures(float[] input, float[] output) {
      int inputs = InputCount, outputs = OutputCount;
      if (input == null || output == null || input.Length % inputs != 0 || output.Length != input.Length / inputs * outputs)
        throw new ArgumentException("input: a multiple of InputCount (" + inputs + ") floats; output: OutputCount (" + outputs + ") per input row");
      int rows = input.Length / inputs;
      Check(Native.posemend_model_run_inputs(Handle, input, (UIntPtr)inputs, output, (UIntPtr)outputs, (UIntPtr)rows));
    }
    // A whole recording offline: frames x 17 joints in and out (frame-major).
    public void DenoiseFrames(Joint[] input, Joint[] output, Options options) {
      if (input == null || output == null || input.Length != output.Length || input.Length % JointCount != 0)
        throw new ArgumentException("input and output: the same length, a multiple of 17");
      Check(Native.posemend_model_denoise_frames(Handle, input, output, (UIntPtr)(input.Length / JointCount), ref options));
    }
    public void Dispose() {
      if (handle != IntPtr.Zero) Native.posemend_model_close(handle);
      handle = IntPtr.Zero;
      GC.SuppressFinalize(this);
    }
    ~Model() { if (handle != IntPtr.Zero) Native.posemend_model_close(handle); }
  }

  // One skeleton's live denoiser: Push a frame, get the denoised frame. The class a MonoBehaviour
  // holds (see the top of this file). The model may be disposed before the Denoiser.
  public sealed class Denoiser : IDisposable {
    IntPtr handle;
    Model owned;  // set by the path constructor

    public Denoiser(Model model, Options options) {
      IntPtr h;
      Check(Native.posemend_stream_create(model.Handle, ref options, out h));
      handle = h;
    }
    public Denoiser(Model model) : this(model, Options.Default()) {}
    // Opens the model itself (disposed with the Denoiser).
    public static Denoiser Open(string modelPath, Options options) {
      Model m = Model.Open(modelPath);
      try {
        Denoiser d = new Denoiser(m, options);
        d.owned = m;
        return d;
      } catch {
        m.Dispose();
        throw;
      }
    }

    IntPtr Live {
      get {
        if (handle == IntPtr.Zero) throw new ObjectDisposedException("Posemend.Denoiser");
        return handle;
      }
    }
    static void CheckFrames(Joint[] input, Joint[] output) {
      if (input == null || output == null || input.Length != JointCount || output.Length != JointCount)
        throw new ArgumentException("input and output must hold 17 joints");
    }
    // input and output: 17 joints each (Kinect17 order); they may be the same array. Body 0.
    public void Push(Joint[] input, Joint[] output) {
      CheckFrames(input, output);
      Check(Native.posemend_stream_push(Live, input, output));
    }
    // One body's frame (ABI 5): each body id keeps its own state. Status.Limit for a new body
    // while MaxBodies are live.
    public void Push(uint bodyId, Joint[] input, Joint[] output) {
      CheckFrames(input, output);
      Check(Native.posemend_stream_push_body(Live, bodyId, input, output));
    }
    // Frees a body's state (the sensor lost it); false if it was not live.
    public bool RemoveBody(uint bodyId) {
      int removed;
      Check(Native.posemend_stream_remove_body(Live, bodyId, out removed));
      return removed != 0;
    }
    // At most maxBodies (1 .. 1024) live; a body silent for timeoutFrames frames of this Denoiser
    // (all bodies counted; 0 = never) is dropped. Defaults 16 and 300.
    public void SetBodyLimits(int maxBodies, long timeoutFrames) {
      Check(Native.posemend_stream_set_body_limits(Live, maxBodies, timeoutFrames));
    }
    public int BodyCount { get { int n; Check(Native.posemend_stream_body_count(Live, out n)); return n; } }
    // Forgets every body.
    public void Reset() {
      Check(Native.posemend_stream_reset(Live));
    }
    public void Dispose() {
      if (handle != IntPtr.Zero) Native.posemend_stream_destroy(handle);
      handle = IntPtr.Zero;
      if (owned != null) owned.Dispose();
      owned = null;
      GC.SuppressFinalize(this);
    }
    ~Denoiser() { if (handle != IntPtr.Zero) Native.posemend_stream_destroy(handle); }
  }
}
