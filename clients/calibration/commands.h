// `ambulo` subcommands for virtual IMUs and opportunistic calibration (issue 4):
//
//   ambulo virtual-imu --asf A --amc M (--segment NAME | --all-segments) [--offset x,y,z]
//       [--rotation w,x,y,z] [--misorient DEG] [--displace-rot DEG] [--displace-lin M]
//       [--rate HZ] [--noise MODEL] [--smoothing METHOD --span S] [--camera-rate HZ]
//       [--camera-jitter M,DEG] [--seed N] <out-session>
//       a session directory: imu/<segment>.csv per sensor and skeleton.csv (Kinect joint names);
//       stdout: JSON with the sensors and the true calibration quaternion of each misplacement
//   ambulo calibrate <session> --sensor ID --joint JOINT [--mount w,x,y,z] [--method wahba|thesis]
//       [--time-offset S] [--max-offset S] [--json]
//       {"quaternion": [w,x,y,z], "angle_deg", "residual_deg", "frames_used", "time_offset_s",
//        "status": "ok" | "poor_fit" | "<CODE>: message", ...}
//   ambulo rectify <session> --sensor ID --quaternion w,x,y,z <out-session>
//   ambulo eval virtual-imu-broad <broad-dir>      virtual vs real IMU, per smoothing method
//   ambulo eval calibration-broad <broad-dir>      known rotations, 30 Hz jittered camera
//   ambulo eval calibration-mocap <cmu-dir>        synthetic wrist cases with misplacement
//
// Machine-readable output is one JSON object on stdout; progress and errors go to stderr. A
// failing command throws CLI::RuntimeError(1) after printing its error; it writes no output
// directory.
#pragma once

#include <CLI/CLI.hpp>

namespace ambulo::cli::calibration {

// Adds the subcommands above to `app` (reusing an existing "eval" parent).
void RegisterCalibrationCommands(CLI::App& app);

}  // namespace ambulo::cli::calibration

namespace ambulo::cli {
// The entry point named in the task brief.
inline void RegisterCalibrationCommands(CLI::App& app) { calibration::RegisterCalibrationCommands(app); }
}  // namespace ambulo::cli
