// The few UnityEngine declarations the package's sample uses, so that tests/test_unity.cpp can
// compile it with mcs (no Unity on the machine). Signatures follow Unity's scripting reference;
// the bodies only make the test program run.
using System;

namespace UnityEngine {
public class Object {}
public class Component : Object {
  public Transform transform = new Transform();
}
public class Transform : Component {
  public Vector3 TransformPoint(Vector3 p) { return p; }
}
public class Behaviour : Component {}
public class MonoBehaviour : Behaviour {}
public struct Vector3 {
  public float x, y, z;
  public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
}
public struct Color {
  public float r, g, b, a;
  public Color(float r, float g, float b, float a = 1f) { this.r = r; this.g = g; this.b = b; this.a = a; }
  public static Color green { get { return new Color(0, 1, 0); } }
  public static Color red { get { return new Color(1, 0, 0); } }
}
public static class Debug {
  public static void DrawLine(Vector3 start, Vector3 end, Color color) {}
}
public static class Gizmos {
  public static Color color { get; set; }
  public static void DrawSphere(Vector3 center, float radius) {}
}
public static class Time {
  public static float deltaTime { get { return 1f / 30f; } }
}
public static class Application {
  public static string streamingAssetsPath { get { return "."; } }
}
[AttributeUsage(AttributeTargets.Field)]
public class TooltipAttribute : Attribute {
  public TooltipAttribute(string tooltip) {}
}
}
