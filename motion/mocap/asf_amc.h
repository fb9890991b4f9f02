// Acclaim ASF/AMC motion capture (CMU Graphics Lab conventions), parsed from text.
//
// ASF: `:units` (mass, length, angle deg|rad), `:root` (order, axis, position, orientation),
// `:bonedata` (id, name, direction, length, axis + order, dof, limits), `:hierarchy`.
// AMC: optional `:FULLY-SPECIFIED`, `:DEGREES`/`:RADIANS`, then frames: a frame number line
// followed by `bonename v1 v2 ...` lines, values in the order of that bone's `dof` line (root:
// the `:root order` line). CRLF line endings and `#` comments are accepted.
//
// Lengths are converted to metres on parsing. The CMU convention is: ASF value × (1 / length)
// gives inches, so metres = value × 0.0254 / length (length 0.45 -> ×0.05644). Angles are kept in
// radians. Errors name the section/line: "asf line 12: bone 'lfemur': bad direction".
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "motion/core/status.h"

namespace ambulo::motion::mocap {

enum class Dof { kTx, kTy, kTz, kRx, kRy, kRz };

struct AsfBone {
  std::string name;
  int id = 0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitY();  // unit, in the world frame at rest
  double length_m = 0.0;
  Eigen::Vector3d axis_rad = Eigen::Vector3d::Zero();  // Euler angles of the bone's local frame
  std::string axis_order = "XYZ";                       // order the axis angles are applied in
  std::vector<Dof> dofs;                                // AMC value order
  int parent = -1;                                      // bone index; -1 = the root
};

struct AsfSkeleton {
  std::string name;
  double length_to_m = 0.0254 / 0.45;  // metres per ASF length unit
  bool degrees = true;
  std::vector<Dof> root_order{Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRx, Dof::kRy, Dof::kRz};
  std::string root_axis_order = "XYZ";
  Eigen::Vector3d root_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_orientation_rad = Eigen::Vector3d::Zero();
  std::vector<AsfBone> bones;  // every bone's parent comes before it

  // Index of a bone by name, or -1. "root" is not a bone; see SegmentIndex in kinematics.h.
  int FindBone(std::string_view name) const;
};

// One AMC frame: the dof values of the root and of every bone, SI units (m, rad).
struct AmcFrame {
  int number = 0;
  std::vector<double> root;                 // root_order values
  std::vector<std::vector<double>> bones;  // per bone (skeleton order), its dofs; missing -> 0
};

struct AmcMotion {
  std::vector<AmcFrame> frames;
};

StatusOr<AsfSkeleton> ParseAsf(std::string_view text);
// Bone lines must name bones of `skeleton` with exactly their dof count.
StatusOr<AmcMotion> ParseAmc(std::string_view text, const AsfSkeleton& skeleton);

// Rotation matrix of Euler angles (rad) applied in `order` about fixed axes ("XYZ": first X,
// then Y, then Z, i.e. Rz·Ry·Rx), the Acclaim convention for `axis` and for dof rotations.
Eigen::Matrix3d EulerMatrix(const Eigen::Vector3d& angles_rad, std::string_view order);

}  // namespace ambulo::motion::mocap
