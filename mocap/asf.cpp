#include "mocap/asf.h"

#include <numbers>
#include <algorithm>
#include <functional>
#include <limits>

#include "core/text.h"
#include "mocap/limits.h"

namespace posemend {

std::string_view dof_name(Dof d) {
  switch (d) {
    case Dof::kTx: return "tx";
    case Dof::kTy: return "ty";
    case Dof::kTz: return "tz";
    case Dof::kRx: return "rx";
    case Dof::kRy: return "ry";
    case Dof::kRz: return "rz";
  }
  return "?";
}

namespace {

bool parse_dof(std::string_view s, Dof& d) {
  static constexpr std::pair<std::string_view, Dof> kNames[] = {{"tx", Dof::kTx}, {"ty", Dof::kTy}, {"tz", Dof::kTz},
                                                                {"rx", Dof::kRx}, {"ry", Dof::kRy}, {"rz", Dof::kRz}};
  for (const auto& [name, value] : kNames)
    if (iequals(s, name)) {
      d = value;
      return true;
    }
  return false;
}

bool valid_axis_order(std::string_view s) {
  if (s.size() != 3) return false;
  bool seen[3] = {false, false, false};
  for (char c : s) {
    const int a = (c == 'X' || c == 'x') ? 0 : (c == 'Y' || c == 'y') ? 1 : (c == 'Z' || c == 'z') ? 2 : -1;
    if (a < 0 || seen[a]) return false;
    seen[a] = true;
  }
  return true;
}

class AsfParser {
 public:
  AsfParser(std::string_view text, const std::string& file) : s_(text, file) { raw_.file = file; }

  RawAsf parse() {
    s_.skip_empty_lines('#');
    if (s_.at_end()) s_.fail_here("empty file, expected an ASF skeleton (:version, :units, :root, :bonedata, :hierarchy)");
    while (true) {
      s_.skip_empty_lines('#');
      if (s_.at_end()) break;
      const Token kw = s_.token();
      if (kw.text.empty() || kw.text[0] != ':') s_.fail(kw, "unexpected '" + std::string(kw.text) + "', expected a section keyword such as :bonedata");
      if (kw.text == ":version") {
        raw_.version = std::string(s_.rest_of_line().text);
      } else if (kw.text == ":name") {
        raw_.name = std::string(s_.rest_of_line().text);
      } else if (kw.text == ":units") {
        s_.next_line();
        parse_units();
      } else if (kw.text == ":documentation") {
        s_.next_line();
        parse_documentation();
      } else if (kw.text == ":root") {
        s_.next_line();
        parse_root();
        have_root_ = true;
      } else if (kw.text == ":bonedata") {
        s_.next_line();
        parse_bonedata();
        have_bonedata_ = true;
      } else if (kw.text == ":hierarchy") {
        s_.next_line();
        parse_hierarchy();
        have_hierarchy_ = true;
      } else {
        s_.fail(kw, "unknown section '" + std::string(kw.text) +
                        "', expected :version, :name, :units, :documentation, :root, :bonedata or :hierarchy");
      }
    }
    for (const auto& [have, name] : {std::pair{have_root_, ":root"}, {have_bonedata_, ":bonedata"}, {have_hierarchy_, ":hierarchy"}})
      if (!have) s_.fail_here(std::string("missing section '") + name + "', an ASF skeleton needs :root, :bonedata and :hierarchy");
    check_plausible();
    return std::move(raw_);
  }

 private:
  // A number whose plausibility depends on :units, which may come anywhere: checked at the end.
  enum class Kind { kLength, kPosition, kAngle };
  struct Pending {
    SourceLocation at;
    std::string what;
    double value;
    Kind kind;
  };

  void check_plausible() const {
    const double mpu = raw_.units.metres_per_unit();
    const bool deg = raw_.units.degrees;
    for (const Pending& p : pending_) {
      const double metres_limit = p.kind == Kind::kLength ? limits::kMaxBoneLengthM : limits::kMaxPositionM;
      const double limit = p.kind == Kind::kAngle ? (deg ? limits::kMaxAngleDeg : limits::kMaxAngleDeg * std::numbers::pi / 180.0)
                                                  : metres_limit / mpu;
      if (std::abs(p.value) <= limit) continue;
      const std::string unit =
          p.kind == Kind::kAngle ? std::string(deg ? "degrees" : "radians") : "units (" + limits::number(metres_limit) + " m)";
      throw InputError(p.at, limits::implausible(p.what, p.value, limit, unit));
    }
  }

  double checked_number(const std::string& what, Kind kind) {
    const Token t = s_.token();
    const double v = s_.to_double(t, what);
    pending_.push_back({s_.location(t), what, v, kind});
    return v;
  }

  Vec3 three_numbers(const std::string& what, Kind kind) {
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = checked_number(what + " component " + std::to_string(i + 1), kind);
    return v;
  }

  // True when the next line starts a new section (a ':' keyword); does not consume it.
  bool at_section() {
    s_.skip_empty_lines('#');
    return s_.at_end() || s_.peek() == ':';
  }

  void expect_line_end(const std::string& what) {
    if (!s_.at_line_end()) {
      const Token extra = s_.token();
      s_.fail(extra, "unexpected '" + std::string(extra.text) + "' after " + what + ", expected the end of the line");
    }
    s_.next_line();
  }

  void parse_units() {
    while (!at_section()) {
      const Token key = s_.token();
      if (key.text == "mass") {
        raw_.units.mass = s_.to_double(s_.token(), "units mass");
      } else if (key.text == "length") {
        const Token v = s_.token();
        raw_.units.length = s_.to_double(v, "units length");
        if (raw_.units.length <= 0) s_.fail(v, "units length must be positive");
        // length L means (1 / L) inches per file unit.
        const double lo = 0.0254 / limits::kMaxMetresPerUnit, hi = 0.0254 / limits::kMinMetresPerUnit;
        if (raw_.units.length < lo || raw_.units.length > hi)
          s_.fail(v, limits::out_of_range("units length", raw_.units.length, lo, hi, "(1 / L inches per unit)"));
      } else if (key.text == "angle") {
        const Token v = s_.token();
        if (iequals(v.text, "deg")) raw_.units.degrees = true;
        else if (iequals(v.text, "rad")) raw_.units.degrees = false;
        else s_.fail(v, "angle unit '" + std::string(v.text) + "', expected deg or rad");
      } else {
        s_.fail(key, "unknown unit '" + std::string(key.text) + "', expected mass, length or angle");
      }
      expect_line_end("a unit");
    }
  }

  void parse_documentation() {
    while (!at_section()) {
      const Token line = s_.rest_of_line();
      if (!raw_.documentation.empty()) raw_.documentation += '\n';
      raw_.documentation += line.text;
    }
  }

  std::vector<Dof> parse_dof_list(bool root_order) {
    std::vector<Dof> dofs;
    while (!s_.at_line_end()) {
      const Token t = s_.token();
      Dof d{};
      if (!parse_dof(t.text, d))
        s_.fail(t, "unknown degree of freedom '" + std::string(t.text) + "', expected one of tx ty tz rx ry rz");
      if (!root_order && d <= Dof::kTz)
        s_.fail(t, "translation dof '" + std::string(t.text) + "' on a bone is not supported, expected rx, ry or rz");
      if (std::find(dofs.begin(), dofs.end(), d) != dofs.end())
        s_.fail(t, "degree of freedom '" + std::string(t.text) + "' listed twice");
      dofs.push_back(d);
    }
    s_.next_line();
    return dofs;
  }

  void parse_root() {
    while (!at_section()) {
      const Token key = s_.token();
      if (key.text == "order") {
        raw_.root_order = parse_dof_list(true);
        continue;
      }
      if (key.text == "axis") {
        const Token v = s_.token();
        if (!valid_axis_order(v.text)) s_.fail(v, "root axis '" + std::string(v.text) + "', expected an order such as XYZ");
        raw_.root_axis_order = std::string(v.text);
      } else if (key.text == "position") {
        raw_.root_position = three_numbers("root position", Kind::kPosition);
      } else if (key.text == "orientation") {
        raw_.root_orientation = three_numbers("root orientation", Kind::kAngle);
      } else {
        s_.fail(key, "unknown root field '" + std::string(key.text) + "', expected order, axis, position or orientation");
      }
      expect_line_end("a root field");
    }
  }

  void parse_limits(RawBone& bone, const Token& key) {
    // One "(lo hi)" pair per dof, possibly over several lines.
    const std::size_t want = bone.dof.size();
    if (want == 0) s_.fail(key, "limits given before dof (or for a bone without dof), expected dof first");
    while (bone.limits.size() < want) {
      if (s_.at_line_end()) {
        s_.next_line();
        s_.skip_empty_lines('#');
        if (s_.at_end()) s_.fail_here("unexpected end of file in limits, expected " + std::to_string(want) + " (lo hi) pairs");
        continue;
      }
      Token lo = s_.token();
      if (lo.text.empty() || lo.text.front() != '(') s_.fail(lo, "limit '" + std::string(lo.text) + "', expected '(lo hi)'");
      lo.text.remove_prefix(1);
      ++lo.column;
      Token hi = lo.text.empty() ? s_.token() : s_.token();
      if (lo.text.empty()) {  // "( lo hi )" written with a space after the parenthesis
        lo = hi;
        hi = s_.token();
      }
      if (hi.text.size() > 1 && hi.text.back() == ')') {
        hi.text.remove_suffix(1);
      } else {
        const Token close = s_.token();
        if (close.text != ")") s_.fail(hi, "limit '" + std::string(hi.text) + "', expected 'hi)'");
      }
      const double l = limit_value(lo), h = limit_value(hi);
      bone.limits.emplace_back(l, h);
    }
    expect_line_end("limits");
  }

  double limit_value(const Token& t) {
    // Limits may be unbounded ("-inf", "inf"); motion values may not.
    if (iequals(t.text, "inf") || iequals(t.text, "+inf")) return std::numeric_limits<double>::infinity();
    if (iequals(t.text, "-inf")) return -std::numeric_limits<double>::infinity();
    return s_.to_double(t, "limit");
  }

  void parse_bonedata() {
    while (!at_section()) {
      const Token begin = s_.token();
      if (begin.text != "begin") s_.fail(begin, "'" + std::string(begin.text) + "' in :bonedata, expected 'begin'");
      s_.next_line();
      RawBone bone;
      bone.where = s_.location(begin);
      bool have_name = false, have_direction = false, have_length = false;
      while (true) {
        s_.skip_empty_lines('#');
        if (s_.at_end()) s_.fail_here("unexpected end of file inside a bone, expected 'end'");
        const Token key = s_.token();
        if (key.text == "end") {
          s_.next_line();
          break;
        }
        if (key.text == "id") {
          bone.id = static_cast<int>(s_.to_int(s_.token(), "bone id"));
        } else if (key.text == "name") {
          const Token n = s_.token();
          if (n.empty()) s_.fail(n, "missing bone name");
          bone.name = std::string(n.text);
          have_name = true;
          for (const RawBone& other : raw_.bones)
            if (other.name == bone.name)
              s_.fail(n, "duplicate bone '" + bone.name + "' (first defined at line " + std::to_string(other.where.line) + ")");
          if (bone.name == "root") s_.fail(n, "a bone may not be called 'root'");
        } else if (key.text == "direction") {
          bone.direction = three_numbers("bone direction", Kind::kLength);
          have_direction = true;
        } else if (key.text == "length") {
          const Token v = s_.token();
          bone.length = s_.to_double(v, "bone length");
          if (bone.length < 0) s_.fail(v, "bone length is negative");
          pending_.push_back({s_.location(v), "bone length", bone.length, Kind::kLength});
          have_length = true;
        } else if (key.text == "axis") {
          bone.axis = three_numbers("bone axis", Kind::kAngle);
          const Token order = s_.token();
          if (!valid_axis_order(order.text)) s_.fail(order, "axis order '" + std::string(order.text) + "', expected an order such as XYZ");
          bone.axis_order = std::string(order.text);
        } else if (key.text == "dof") {
          bone.dof = parse_dof_list(false);
          continue;
        } else if (key.text == "limits") {
          parse_limits(bone, key);
          continue;
        } else if (key.text == "bodymass" || key.text == "cofmass") {
          s_.to_double(s_.token(), std::string(key.text));
        } else {
          s_.fail(key, "unknown bone field '" + std::string(key.text) +
                           "', expected id, name, direction, length, axis, dof, limits or end");
        }
        expect_line_end("bone field '" + std::string(key.text) + "'");
      }
      if (!have_name) throw InputError(bone.where, "bone without a name");
      if (!have_direction) throw InputError(bone.where, "bone '" + bone.name + "' has no direction");
      if (!have_length) throw InputError(bone.where, "bone '" + bone.name + "' has no length");
      if (!bone.limits.empty() && bone.limits.size() != bone.dof.size())
        throw InputError(bone.where, "bone '" + bone.name + "' has " + std::to_string(bone.limits.size()) +
                                         " limits for " + std::to_string(bone.dof.size()) + " dof");
      const double n = bone.direction.stableNorm();  // no overflow for large components
      if (n == 0 && bone.length > 0) throw InputError(bone.where, "bone '" + bone.name + "' has a zero direction");
      if (n > 0) bone.direction /= n;
      raw_.bones.push_back(std::move(bone));
    }
  }

  void parse_hierarchy() {
    s_.skip_empty_lines('#');
    const Token begin = s_.token();
    if (begin.text != "begin") s_.fail(begin, "'" + std::string(begin.text) + "' in :hierarchy, expected 'begin'");
    s_.next_line();
    while (true) {
      s_.skip_empty_lines('#');
      if (s_.at_end()) s_.fail_here("unexpected end of file in :hierarchy, expected 'end'");
      const Token first = s_.token();
      if (first.text == "end") {
        s_.next_line();
        break;
      }
      RawHierarchyLine line;
      line.parent = std::string(first.text);
      line.where.push_back(s_.location(first));
      while (!s_.at_line_end()) {
        const Token child = s_.token();
        line.children.emplace_back(child.text);
        line.where.push_back(s_.location(child));
      }
      if (line.children.empty()) s_.fail(first, "hierarchy line for '" + line.parent + "' lists no children");
      s_.next_line();
      raw_.hierarchy.push_back(std::move(line));
    }
  }

  TextScanner s_;
  RawAsf raw_;
  std::vector<Pending> pending_;
  bool have_root_ = false, have_bonedata_ = false, have_hierarchy_ = false;
};

}  // namespace

RawAsf parse_asf(std::string_view text, const std::string& file_name) { return AsfParser(text, file_name).parse(); }

RawAsf read_asf(const std::string& path) {
  const std::string text = read_text_file(path);
  return parse_asf(text, path);
}

AsfSkeleton AsfSkeleton::build(const RawAsf& raw) {
  AsfSkeleton sk;
  sk.file = raw.file;
  sk.metres_per_unit = raw.units.metres_per_unit();
  sk.degrees = raw.units.degrees;
  const double to_rad = raw.units.degrees ? std::numbers::pi / 180.0 : 1.0;

  std::unordered_map<std::string, int> bone_of;  // name -> index into raw.bones
  for (std::size_t i = 0; i < raw.bones.size(); ++i) bone_of[raw.bones[i].name] = static_cast<int>(i);

  // children[name] in :hierarchy order; each bone may have exactly one parent.
  std::unordered_map<std::string, std::vector<std::string>> children;
  std::unordered_map<std::string, SourceLocation> parent_of_where;
  for (const RawHierarchyLine& line : raw.hierarchy) {
    if (line.parent != "root" && bone_of.count(line.parent) == 0)
      throw InputError(line.where[0], "unknown bone '" + line.parent + "' in :hierarchy, expected root or a bone from :bonedata");
    for (std::size_t c = 0; c < line.children.size(); ++c) {
      const std::string& child = line.children[c];
      const SourceLocation& at = line.where[c + 1];
      if (child == "root") throw InputError(at, "root listed as a child in :hierarchy (a cycle), the root has no parent");
      if (bone_of.count(child) == 0)
        throw InputError(at, "unknown bone '" + child + "' in :hierarchy, expected a bone from :bonedata");
      if (const auto it = parent_of_where.find(child); it != parent_of_where.end())
        throw InputError(at, "bone '" + child + "' has a second parent in :hierarchy (first at line " +
                                 std::to_string(it->second.line) + "), expected a tree");
      parent_of_where[child] = at;
      children[line.parent].push_back(child);
    }
  }

  if (raw.root_order.empty()) throw InputError({raw.file, 0, 0}, ":root has no 'order', expected e.g. 'order TX TY TZ RX RY RZ'");
  // Root segment.
  sk.names.push_back("root");
  sk.parent.push_back(-1);
  sk.offset_m.push_back(Vec3::Zero());
  const Mat3 c_root = euler_applied_in_order(raw.root_orientation * to_rad, raw.root_axis_order);
  sk.axis.push_back(c_root);
  sk.axis_inverse.push_back(c_root.transpose());
  sk.dof.push_back(raw.root_order);
  sk.root_position_m = raw.root_position * sk.metres_per_unit;

  // Depth-first from the root; a bone met twice on the current path is a cycle.
  std::vector<std::string> path;
  std::function<void(const std::string&, int)> visit = [&](const std::string& name, int parent_index) {
    const auto it = children.find(name);
    if (it == children.end()) return;
    for (const std::string& child : it->second) {
      if (std::find(path.begin(), path.end(), child) != path.end())
        throw InputError(parent_of_where[child], "cycle in :hierarchy through bone '" + child + "'");
      const RawBone& b = raw.bones[static_cast<std::size_t>(bone_of[child])];
      const int segment = sk.segment_count();
      sk.names.push_back(b.name);
      sk.parent.push_back(parent_index);
      sk.offset_m.push_back(b.direction * b.length * sk.metres_per_unit);
      const Mat3 c = euler_applied_in_order(b.axis * to_rad, b.axis_order);
      sk.axis.push_back(c);
      sk.axis_inverse.push_back(c.transpose());
      sk.dof.push_back(b.dof);
      path.push_back(child);
      visit(child, segment);
      path.pop_back();
    }
  };
  path.push_back("root");
  visit("root", 0);

  // A bone that is a child somewhere but never reached sits on a cycle detached from the root.
  for (const auto& [child, at] : parent_of_where)
    if (std::find(sk.names.begin(), sk.names.end(), child) == sk.names.end())
      throw InputError(at, "cycle in :hierarchy: bone '" + child + "' is not reachable from root");
  for (const RawBone& b : raw.bones)
    if (std::find(sk.names.begin(), sk.names.end(), b.name) == sk.names.end())
      throw InputError(b.where, "bone '" + b.name + "' is not attached in :hierarchy");

  for (const Mat3& c : sk.axis) sk.axis_is_identity.push_back(c == Mat3::Identity() ? 1 : 0);
  int offset = 0;
  for (std::size_t i = 0; i < sk.names.size(); ++i) {
    sk.channel_offset.push_back(offset);
    offset += static_cast<int>(sk.dof[i].size());
    sk.index[sk.names[i]] = static_cast<int>(i);
  }
  sk.channel_count = offset;
  return sk;
}

}  // namespace posemend
