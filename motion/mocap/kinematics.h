// Forward kinematics of an ASF skeleton driven by an AMC motion (Acclaim convention).
//
// For bone b with axis rotation C_b (EulerMatrix(axis, axis order)) and motion rotation M_b
// (its dof rotations applied in dof order), the world rotation is G_b = G_parent · C_b M_b C_bᵀ
// and the bone runs from its parent's end to end = start + G_b · (length · direction). The root
// has G_root = C_root M_root C_rootᵀ and starts at position + (TX, TY, TZ). The *segment frame*
// of a bone is its local axis frame, world orientation R_b = G_b C_b (R_root = C_root M_root);
// at rest it equals C_b. World frame: the mocap frame (CMU: y up), metres.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "motion/core/status.h"
#include "motion/mocap/asf_amc.h"

namespace ambulo::motion::mocap {

// One segment's pose over time.
struct SegmentTrack {
  std::string name;                            // "root" or the bone name
  int parent = -1;                             // segment index, -1 for the root
  Eigen::Vector3d direction_local = Eigen::Vector3d::UnitY();  // bone direction, segment frame
  double length_m = 0.0;
  std::vector<Eigen::Quaterniond> orientation;  // segment frame -> world
  std::vector<Eigen::Vector3d> start_m;         // proximal joint, world
  std::vector<Eigen::Vector3d> end_m;           // distal joint, world
};

struct MotionTracks {
  double frame_rate_hz = 120.0;
  std::vector<double> t;               // s, frame i at i / frame_rate_hz
  std::vector<SegmentTrack> segments;  // [0] = root, [1 + i] = skeleton bone i

  // Index of a segment by name ("root" or a bone), or -1.
  int SegmentIndex(std::string_view name) const;
};

// Runs FK over every frame. Fails on a non-positive frame rate, a motion whose frames do not
// match the skeleton, or translation dofs on bones (not supported).
StatusOr<MotionTracks> ForwardKinematics(const AsfSkeleton& skeleton, const AmcMotion& motion,
                                         double frame_rate_hz = 120.0);

}  // namespace ambulo::motion::mocap
