// Acclaim ASF skeletons. A file parses into an editable RawAsf (a tree of named bones, as
// written), which AsfSkeleton::build turns into the flat runtime form that forward
// kinematics runs over (parents as indices, depth-first order, precomputed axis matrices).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/error.h"
#include "mocap/geometry.h"

namespace posemend {

// A degree of freedom of a bone or of the root, as named in the ASF (`rx`, `TX`, ...).
enum class Dof : std::uint8_t { kTx, kTy, kTz, kRx, kRy, kRz };

struct AsfUnits {
  double mass = 1.0;
  double length = 1.0;  // `:units length L`: file lengths are inches scaled by L
  bool degrees = true;  // `:units angle deg|rad`
  // Metres per file length unit: (1 / L) inches. CMU's 0.45 gives 0.056444.
  double metres_per_unit() const { return 0.0254 / length; }
};

struct RawBone {
  int id = 0;
  std::string name;
  Vec3 direction = Vec3::Zero();  // unit vector in the global rest frame (as written)
  double length = 0;              // file units
  Vec3 axis = Vec3::Zero();       // local frame as Euler angles (file angle unit), indexed x, y, z
  std::string axis_order = "XYZ"; // application order of `axis`
  std::vector<Dof> dof;           // in file order; the AMC lists values in this order
  std::vector<std::pair<double, double>> limits;  // one per dof (file angle unit), may be empty
  SourceLocation where;           // the bone's `begin` line
};

struct RawHierarchyLine {
  std::string parent;
  std::vector<std::string> children;
  std::vector<SourceLocation> where;  // [0] = parent token, [1 + i] = children[i]
};

// Everything an ASF file says, editable. Bone order is file order.
struct RawAsf {
  std::string file;
  std::string version;
  std::string name;
  AsfUnits units;
  std::string documentation;
  std::vector<Dof> root_order;        // `:root order`, e.g. TX TY TZ RX RY RZ
  std::string root_axis_order = "XYZ";
  Vec3 root_position = Vec3::Zero();     // file units
  Vec3 root_orientation = Vec3::Zero();  // file angle unit, indexed x, y, z
  std::vector<RawBone> bones;
  std::vector<RawHierarchyLine> hierarchy;
};

// Parses ASF text. `file_name` is used in error messages. Throws InputError.
RawAsf parse_asf(std::string_view text, const std::string& file_name);
RawAsf read_asf(const std::string& path);

// The runtime skeleton: segment 0 is the root, then bones in depth-first order of the
// hierarchy (children in the order :hierarchy lists them). Immutable once built.
struct AsfSkeleton {
  std::string file;
  double metres_per_unit = 1;
  bool degrees = true;
  std::vector<std::string> names;          // segments
  std::vector<int> parent;                 // -1 for the root
  std::vector<Vec3> offset_m;              // direction * length, metres, global rest frame
  std::vector<Mat3> axis;                  // C: the bone's local frame in the global rest frame
  std::vector<Mat3> axis_inverse;          // C^-1
  std::vector<char> axis_is_identity;      // C == I exactly (axis 0 0 0): M = R, no products
  std::vector<std::vector<Dof>> dof;       // per segment; the root's is its `:root order`
  std::vector<int> channel_offset;         // first value of the segment in a motion frame
  int channel_count = 0;                   // values per motion frame
  Vec3 root_position_m = Vec3::Zero();
  std::unordered_map<std::string, int> index;

  // Builds from the raw form; checks the hierarchy (unknown names, cycles, duplicates,
  // bones missing from it) and reports problems at their place in the file.
  static AsfSkeleton build(const RawAsf& raw);
  int segment_count() const { return static_cast<int>(names.size()); }
  int find(const std::string& name) const {
    const auto it = index.find(name);
    return it == index.end() ? -1 : it->second;
  }
};

std::string_view dof_name(Dof d);

}  // namespace posemend
