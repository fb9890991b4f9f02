#include "motion/mocap/asf_amc.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numbers>
#include <optional>

#include <Eigen/Geometry>

namespace ambulo::motion::mocap {
namespace {

struct Line {
  int number = 0;  // 1-based
  std::vector<std::string> tokens;
};

// Splits into lines (LF or CRLF), drops '#' comments, tokenizes on whitespace; keeps empty lines
// out.
std::vector<Line> Tokenize(std::string_view text) {
  std::vector<Line> lines;
  int number = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(pos, end - pos);
    ++number;
    if (const auto hash = raw.find('#'); hash != std::string_view::npos) raw = raw.substr(0, hash);
    Line line{number, {}};
    std::size_t i = 0;
    while (i < raw.size()) {
      while (i < raw.size() && std::isspace(static_cast<unsigned char>(raw[i]))) ++i;
      std::size_t j = i;
      while (j < raw.size() && !std::isspace(static_cast<unsigned char>(raw[j]))) ++j;
      if (j > i) line.tokens.emplace_back(raw.substr(i, j - i));
      i = j;
    }
    if (!line.tokens.empty()) lines.push_back(std::move(line));
    if (end == text.size()) break;
    pos = end + 1;
  }
  return lines;
}

std::optional<double> ToDouble(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::optional<Dof> ParseDof(const std::string& s) {
  const std::string l = Lower(s);
  if (l == "tx") return Dof::kTx;
  if (l == "ty") return Dof::kTy;
  if (l == "tz") return Dof::kTz;
  if (l == "rx") return Dof::kRx;
  if (l == "ry") return Dof::kRy;
  if (l == "rz") return Dof::kRz;
  return std::nullopt;
}

bool IsAxisOrder(const std::string& s) {
  if (s.size() != 3) return false;
  std::string u = s;
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u.find('X') != std::string::npos && u.find('Y') != std::string::npos &&
         u.find('Z') != std::string::npos;
}

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

Status AsfError(const Line& l, const std::string& msg) {
  return InvalidArgument("asf line " + std::to_string(l.number) + ": " + msg);
}

StatusOr<Eigen::Vector3d> Vec3(const Line& l, std::size_t first, const std::string& what) {
  if (l.tokens.size() < first + 3) return AsfError(l, what + ": expected 3 numbers");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    const auto d = ToDouble(l.tokens[first + static_cast<std::size_t>(k)]);
    if (!d) return AsfError(l, what + ": not a number: '" + l.tokens[first + static_cast<std::size_t>(k)] + "'");
    v[k] = *d;
  }
  return v;
}

bool IsRotation(Dof d) { return d == Dof::kRx || d == Dof::kRy || d == Dof::kRz; }

}  // namespace

Eigen::Matrix3d EulerMatrix(const Eigen::Vector3d& a, std::string_view order) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  for (char c : order) {
    switch (std::toupper(static_cast<unsigned char>(c))) {
      case 'X': m = Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()).toRotationMatrix() * m; break;
      case 'Y': m = Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()).toRotationMatrix() * m; break;
      case 'Z': m = Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix() * m; break;
      default: break;
    }
  }
  return m;
}

int AsfSkeleton::FindBone(std::string_view bone_name) const {
  for (std::size_t i = 0; i < bones.size(); ++i)
    if (bones[i].name == bone_name) return static_cast<int>(i);
  return -1;
}

StatusOr<AsfSkeleton> ParseAsf(std::string_view text) {
  const std::vector<Line> lines = Tokenize(text);
  AsfSkeleton sk;
  double length_unit = 0.45;
  bool saw_units_length = false;
  std::vector<AsfBone> bones;
  std::map<std::string, std::vector<std::string>> children;
  std::vector<std::pair<std::string, int>> hierarchy_order;  // parent names in file order
  std::string section;
  bool in_bone = false;
  bool in_hierarchy = false;
  bool saw_root = false, saw_bonedata = false, saw_hierarchy = false;
  AsfBone bone;
  for (const Line& l : lines) {
    const std::string& key = l.tokens[0];
    if (key[0] == ':') {
      if (in_bone) return AsfError(l, "bone '" + bone.name + "' has no 'end'");
      section = Lower(key);
      if (section == ":name" && l.tokens.size() > 1) sk.name = l.tokens[1];
      if (section == ":root") saw_root = true;
      if (section == ":bonedata") saw_bonedata = true;
      if (section == ":hierarchy") saw_hierarchy = true;
      continue;
    }
    const std::string k = Lower(key);
    if (section == ":units") {
      if (l.tokens.size() < 2) return AsfError(l, ":units: '" + key + "' has no value");
      if (k == "length") {
        const auto v = ToDouble(l.tokens[1]);
        if (!v || *v <= 0) return AsfError(l, ":units: bad length '" + l.tokens[1] + "'");
        length_unit = *v;
        saw_units_length = true;
      } else if (k == "angle") {
        const std::string u = Lower(l.tokens[1]);
        if (u == "deg" || u == "degree" || u == "degrees") sk.degrees = true;
        else if (u == "rad" || u == "radian" || u == "radians") sk.degrees = false;
        else return AsfError(l, ":units: unknown angle unit '" + l.tokens[1] + "'");
      }
    } else if (section == ":root") {
      if (k == "order") {
        sk.root_order.clear();
        for (std::size_t i = 1; i < l.tokens.size(); ++i) {
          const auto d = ParseDof(l.tokens[i]);
          if (!d) return AsfError(l, ":root order: unknown dof '" + l.tokens[i] + "'");
          sk.root_order.push_back(*d);
        }
      } else if (k == "axis") {
        if (l.tokens.size() < 2 || !IsAxisOrder(l.tokens[1]))
          return AsfError(l, ":root axis: expected an order like XYZ");
        sk.root_axis_order = Upper(l.tokens[1]);
      } else if (k == "position") {
        AMBULO_ASSIGN_OR_RETURN(sk.root_position_m, Vec3(l, 1, ":root position"));
      } else if (k == "orientation") {
        AMBULO_ASSIGN_OR_RETURN(sk.root_orientation_rad, Vec3(l, 1, ":root orientation"));
      }
    } else if (section == ":bonedata") {
      if (k == "begin") {
        if (in_bone) return AsfError(l, "bone '" + bone.name + "' has no 'end' before the next 'begin'");
        in_bone = true;
        bone = AsfBone{};
        bone.name.clear();
        continue;
      }
      if (!in_bone) {
        if (k[0] == '(' || k == "limits") continue;
        return AsfError(l, "unexpected '" + key + "' outside begin/end");
      }
      const std::string who = bone.name.empty() ? "bone" : "bone '" + bone.name + "'";
      if (k == "end") {
        if (bone.name.empty()) return AsfError(l, "bone without a name");
        if (bone.direction.norm() < 1e-12 && bone.length_m > 0)
          return AsfError(l, who + ": zero direction");
        if (bone.direction.norm() > 1e-12) bone.direction.normalize();
        bones.push_back(bone);
        in_bone = false;
      } else if (k == "id") {
        const auto v = l.tokens.size() > 1 ? ToDouble(l.tokens[1]) : std::nullopt;
        if (!v) return AsfError(l, who + ": bad id");
        bone.id = static_cast<int>(*v);
      } else if (k == "name") {
        if (l.tokens.size() < 2) return AsfError(l, "bone name missing");
        bone.name = l.tokens[1];
      } else if (k == "direction") {
        AMBULO_ASSIGN_OR_RETURN(bone.direction, Vec3(l, 1, who + ": direction"));
      } else if (k == "length") {
        const auto v = l.tokens.size() > 1 ? ToDouble(l.tokens[1]) : std::nullopt;
        if (!v || *v < 0) return AsfError(l, who + ": bad length");
        bone.length_m = *v;
      } else if (k == "axis") {
        AMBULO_ASSIGN_OR_RETURN(bone.axis_rad, Vec3(l, 1, who + ": axis"));
        if (l.tokens.size() < 5 || !IsAxisOrder(l.tokens[4]))
          return AsfError(l, who + ": axis: expected an order like XYZ after the angles");
        bone.axis_order = Upper(l.tokens[4]);
      } else if (k == "dof") {
        for (std::size_t i = 1; i < l.tokens.size(); ++i) {
          const auto d = ParseDof(l.tokens[i]);
          if (!d) {
            if (Lower(l.tokens[i]) == "l") return AsfError(l, who + ": dof 'l' (bone stretch) is not supported");
            return AsfError(l, who + ": unknown dof '" + l.tokens[i] + "'");
          }
          bone.dofs.push_back(*d);
        }
      } else if (k == "limits" || k[0] == '(' || k == "bodymass" || k == "cofmass") {
        // limits are not enforced
      } else {
        return AsfError(l, who + ": unknown field '" + key + "'");
      }
    } else if (section == ":hierarchy") {
      if (k == "begin") { in_hierarchy = true; continue; }
      if (k == "end") { in_hierarchy = false; continue; }
      if (!in_hierarchy) return AsfError(l, ":hierarchy: line outside begin/end");
      auto& c = children[key];
      for (std::size_t i = 1; i < l.tokens.size(); ++i) c.push_back(l.tokens[i]);
      hierarchy_order.emplace_back(key, l.number);
    }
  }
  if (in_bone) return InvalidArgument("asf: bone '" + bone.name + "' has no 'end'");
  if (!saw_root) return InvalidArgument("asf: no :root section");
  if (!saw_bonedata) return InvalidArgument("asf: no :bonedata section");
  if (!saw_hierarchy) return InvalidArgument("asf: no :hierarchy section");
  (void)saw_units_length;

  sk.length_to_m = 0.0254 / length_unit;
  const double angle_scale = sk.degrees ? std::numbers::pi / 180.0 : 1.0;
  sk.root_position_m *= sk.length_to_m;
  sk.root_orientation_rad *= angle_scale;
  for (AsfBone& b : bones) {
    b.length_m *= sk.length_to_m;
    b.axis_rad *= angle_scale;
  }

  // Order bones parents-first by walking the hierarchy from the root.
  std::map<std::string, int> by_name;
  for (std::size_t i = 0; i < bones.size(); ++i) {
    if (!by_name.emplace(bones[i].name, static_cast<int>(i)).second)
      return InvalidArgument("asf: bone '" + bones[i].name + "' defined twice");
  }
  for (const auto& [parent, line] : hierarchy_order) {
    if (parent != "root" && !by_name.contains(parent))
      return InvalidArgument("asf line " + std::to_string(line) + ": :hierarchy: unknown bone '" + parent + "'");
    for (const std::string& c : children[parent])
      if (!by_name.contains(c))
        return InvalidArgument("asf line " + std::to_string(line) + ": :hierarchy: unknown bone '" + c + "'");
  }
  std::vector<std::pair<std::string, int>> queue{{"root", -1}};
  std::map<std::string, bool> placed;
  for (std::size_t qi = 0; qi < queue.size(); ++qi) {
    const auto [name, parent_index] = queue[qi];
    for (const std::string& c : children[name]) {
      if (placed[c]) return InvalidArgument("asf: :hierarchy: bone '" + c + "' has two parents or a cycle");
      placed[c] = true;
      AsfBone b = bones[static_cast<std::size_t>(by_name[c])];
      b.parent = parent_index;
      sk.bones.push_back(b);
      queue.emplace_back(c, static_cast<int>(sk.bones.size()) - 1);
    }
  }
  for (const AsfBone& b : bones)
    if (!placed[b.name]) return InvalidArgument("asf: bone '" + b.name + "' is not reachable from root in :hierarchy");
  return sk;
}

StatusOr<AmcMotion> ParseAmc(std::string_view text, const AsfSkeleton& sk) {
  const std::vector<Line> lines = Tokenize(text);
  AmcMotion motion;
  bool degrees = sk.degrees;
  std::map<std::string, int, std::less<>> by_name;
  for (std::size_t i = 0; i < sk.bones.size(); ++i) by_name.emplace(sk.bones[i].name, static_cast<int>(i));
  const double angle_scale_deg = std::numbers::pi / 180.0;
  auto err = [](const Line& l, const std::string& m) {
    return InvalidArgument("amc line " + std::to_string(l.number) + ": " + m);
  };
  for (const Line& l : lines) {
    const std::string& key = l.tokens[0];
    if (key[0] == ':') {
      const std::string k = Lower(key);
      if (k == ":degrees") degrees = true;
      if (k == ":radians") degrees = false;
      continue;
    }
    if (l.tokens.size() == 1 && std::isdigit(static_cast<unsigned char>(key[0]))) {
      const auto v = ToDouble(key);
      if (!v) return err(l, "bad frame number '" + key + "'");
      AmcFrame f;
      f.number = static_cast<int>(*v);
      f.root.assign(sk.root_order.size(), 0.0);
      f.bones.resize(sk.bones.size());
      for (std::size_t i = 0; i < sk.bones.size(); ++i) f.bones[i].assign(sk.bones[i].dofs.size(), 0.0);
      motion.frames.push_back(std::move(f));
      continue;
    }
    if (motion.frames.empty()) return err(l, "'" + key + "' before the first frame number");
    AmcFrame& f = motion.frames.back();
    const std::vector<Dof>* dofs = nullptr;
    std::vector<double>* out = nullptr;
    if (key == "root") {
      dofs = &sk.root_order;
      out = &f.root;
    } else {
      const auto it = by_name.find(key);
      if (it == by_name.end()) return err(l, "unknown bone '" + key + "'");
      dofs = &sk.bones[static_cast<std::size_t>(it->second)].dofs;
      out = &f.bones[static_cast<std::size_t>(it->second)];
    }
    if (l.tokens.size() - 1 != dofs->size())
      return err(l, "bone '" + key + "': expected " + std::to_string(dofs->size()) +
                        " values, got " + std::to_string(l.tokens.size() - 1));
    for (std::size_t i = 0; i < dofs->size(); ++i) {
      const auto v = ToDouble(l.tokens[i + 1]);
      if (!v) return err(l, "bone '" + key + "': not a number: '" + l.tokens[i + 1] + "'");
      const double scale = IsRotation((*dofs)[i]) ? (degrees ? angle_scale_deg : 1.0) : sk.length_to_m;
      (*out)[i] = *v * scale;
    }
  }
  if (motion.frames.empty()) return InvalidArgument("amc: no frames");
  return motion;
}

}  // namespace ambulo::motion::mocap
