#include "motion/mocap/kinematics.h"

namespace ambulo::motion::mocap {
namespace {

Eigen::Matrix3d DofRotation(const std::vector<Dof>& dofs, const std::vector<double>& values) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  for (std::size_t i = 0; i < dofs.size(); ++i) {
    Eigen::Vector3d axis;
    switch (dofs[i]) {
      case Dof::kRx: axis = Eigen::Vector3d::UnitX(); break;
      case Dof::kRy: axis = Eigen::Vector3d::UnitY(); break;
      case Dof::kRz: axis = Eigen::Vector3d::UnitZ(); break;
      default: continue;
    }
    m = Eigen::AngleAxisd(values[i], axis).toRotationMatrix() * m;
  }
  return m;
}

}  // namespace

int MotionTracks::SegmentIndex(std::string_view name) const {
  for (std::size_t i = 0; i < segments.size(); ++i)
    if (segments[i].name == name) return static_cast<int>(i);
  return -1;
}

StatusOr<MotionTracks> ForwardKinematics(const AsfSkeleton& sk, const AmcMotion& motion,
                                         double frame_rate_hz) {
  if (!(frame_rate_hz > 0)) return InvalidArgument("forward kinematics: frame rate must be > 0");
  if (motion.frames.empty()) return InvalidArgument("forward kinematics: no frames");
  for (const AsfBone& b : sk.bones) {
    for (Dof d : b.dofs)
      if (d == Dof::kTx || d == Dof::kTy || d == Dof::kTz)
        return Unimplemented("forward kinematics: bone '" + b.name + "': translation dofs are not supported");
  }
  const std::size_t nb = sk.bones.size();
  const std::size_t nf = motion.frames.size();
  MotionTracks out;
  out.frame_rate_hz = frame_rate_hz;
  out.segments.resize(nb + 1);
  out.segments[0].name = "root";
  out.segments[0].direction_local = Eigen::Vector3d::UnitY();
  std::vector<Eigen::Matrix3d> c(nb);
  const Eigen::Matrix3d c_root = EulerMatrix(sk.root_orientation_rad, sk.root_axis_order);
  for (std::size_t i = 0; i < nb; ++i) {
    const AsfBone& b = sk.bones[i];
    c[i] = EulerMatrix(b.axis_rad, b.axis_order);
    SegmentTrack& s = out.segments[i + 1];
    s.name = b.name;
    s.parent = b.parent + 1;  // root (-1) -> segment 0
    s.length_m = b.length_m;
    s.direction_local = c[i].transpose() * b.direction;
  }
  for (SegmentTrack& s : out.segments) {
    s.orientation.resize(nf);
    s.start_m.resize(nf);
    s.end_m.resize(nf);
  }
  out.t.resize(nf);
  std::vector<Eigen::Matrix3d> g(nb);
  std::vector<Eigen::Vector3d> end(nb);
  for (std::size_t f = 0; f < nf; ++f) {
    const AmcFrame& fr = motion.frames[f];
    if (fr.root.size() != sk.root_order.size() || fr.bones.size() != nb)
      return InvalidArgument("forward kinematics: frame " + std::to_string(fr.number) +
                             " does not match the skeleton");
    out.t[f] = static_cast<double>(f) / frame_rate_hz;
    Eigen::Vector3d root_pos = sk.root_position_m;
    for (std::size_t k = 0; k < sk.root_order.size(); ++k) {
      if (sk.root_order[k] == Dof::kTx) root_pos.x() += fr.root[k];
      if (sk.root_order[k] == Dof::kTy) root_pos.y() += fr.root[k];
      if (sk.root_order[k] == Dof::kTz) root_pos.z() += fr.root[k];
    }
    const Eigen::Matrix3d m_root = DofRotation(sk.root_order, fr.root);
    const Eigen::Matrix3d g_root = c_root * m_root * c_root.transpose();
    SegmentTrack& r = out.segments[0];
    r.orientation[f] = Eigen::Quaterniond(c_root * m_root).normalized();
    r.start_m[f] = root_pos;
    r.end_m[f] = root_pos;
    for (std::size_t i = 0; i < nb; ++i) {
      const AsfBone& b = sk.bones[i];
      if (fr.bones[i].size() != b.dofs.size())
        return InvalidArgument("forward kinematics: frame " + std::to_string(fr.number) +
                               ": bone '" + b.name + "' has the wrong number of values");
      const Eigen::Matrix3d& gp = b.parent < 0 ? g_root : g[static_cast<std::size_t>(b.parent)];
      const Eigen::Vector3d& start = b.parent < 0 ? root_pos : end[static_cast<std::size_t>(b.parent)];
      g[i] = gp * c[i] * DofRotation(b.dofs, fr.bones[i]) * c[i].transpose();
      end[i] = start + g[i] * (b.length_m * b.direction);
      SegmentTrack& s = out.segments[i + 1];
      s.orientation[f] = Eigen::Quaterniond(g[i] * c[i]).normalized();
      s.start_m[f] = start;
      s.end_m[f] = end[i];
    }
  }
  return out;
}

}  // namespace ambulo::motion::mocap
