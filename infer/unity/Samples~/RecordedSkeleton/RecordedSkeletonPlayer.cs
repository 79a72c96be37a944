// Plays a recorded skeleton (a posemend CSV, RecordedSkeleton) at its frame rate and draws it:
// bones as lines (Scene and Game view with Gizmos on), joints as spheres, occluded input joints
// in red. With a model, each frame first goes through a live Posemend.Denoiser, exactly as a
// sensor's frames would. Put the CSV and the model under Assets/StreamingAssets; the model is the
// deployment artifact `posemend export model.h5 --out denoiser.pmd` writes (the plug-in reads no
// HDF5).
using UnityEngine;

public class RecordedSkeletonPlayer : MonoBehaviour {
  [Tooltip("A posemend CSV under StreamingAssets (posemend convert ... --out walk.csv)")]
  public string recording = "walk.csv";
  [Tooltip("A posemend model artifact (.pmd: posemend export model.h5 --out denoiser.pmd) under StreamingAssets; empty: draw the recording as it is")]
  public string model = "";
  [Tooltip("Model: the model's own filter (the default model's One Euro, 4 Hz, beta 64); or one of the others with its default parameters")]
  public Posemend.Filter filter = Posemend.Filter.Model;
  public Color boneColor = Color.green;
  public float jointRadius = 0.03f;

  // Each joint's parent, Kinect17 order (-1: the waist).
  static readonly int[] Parent = { -1, 0, 1, 2, 3, 2, 5, 6, 2, 8, 9, 0, 11, 12, 0, 14, 15 };

  RecordedSkeleton skeleton;
  Posemend.Denoiser denoiser;
  readonly Posemend.Joint[] shown = new Posemend.Joint[Posemend.JointCount];
  Posemend.Joint[] input;
  double clock;
  int played = -1;

  void Start() {
    skeleton = RecordedSkeleton.Load(System.IO.Path.Combine(Application.streamingAssetsPath, recording));
    if (model.Length > 0) {
      var options = Posemend.Options.Default();
      options.filter = (int)filter;
      options.convention = (int)Posemend.Convention.Unity;
      options.fps = skeleton.Fps;
      denoiser = Posemend.Denoiser.Open(System.IO.Path.Combine(Application.streamingAssetsPath, model), options);
    }
  }

  void Update() {
    clock += Time.deltaTime;
    int frame = (int)(clock * skeleton.Fps) % skeleton.FrameCount;
    if (frame == played) return;
    if (frame < played && denoiser != null) denoiser.Reset();  // looped: a new take
    played = frame;
    input = skeleton.Frame(frame);
    if (denoiser != null) denoiser.Push(input, shown);
    else System.Array.Copy(input, shown, shown.Length);
    for (int j = 1; j < Posemend.JointCount; ++j)
      Debug.DrawLine(Position(shown[Parent[j]]), Position(shown[j]), boneColor);
  }

  void OnDrawGizmos() {
    if (input == null) return;
    for (int j = 0; j < Posemend.JointCount; ++j) {
      Gizmos.color = input[j].confidence > 0 ? boneColor : Color.red;
      Gizmos.DrawSphere(Position(shown[j]), jointRadius);
    }
  }

  Vector3 Position(Posemend.Joint j) { return transform.TransformPoint(new Vector3(j.px, j.py, j.pz)); }

  void OnDestroy() {
    if (denoiser != null) denoiser.Dispose();
  }
}
