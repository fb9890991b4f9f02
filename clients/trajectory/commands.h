// `ambulo` subcommands for orientation and trajectory reconstruction (issue 6):
//
//   ambulo import broad <broad-dir> <out-root>
//       one session per BROAD trial; the optical orientation goes to
//       reference/orientation.csv (t,qw,qx,qy,qz,movement)
//   ambulo import xio <xio-dir> <out-root>
//       one session per x-io Gait-Tracking walk (IMU "foot", SI units)
//   ambulo orient <session> --sensor ID [--method gyro|ahrs|ahrs6|device] --out quat.csv [--json]
//       t,qw,qx,qy,qz, sensor -> world (z up; x east when a magnetometer is used)
//   ambulo reconstruct <session> --sensor ID [--method ...] [--zupt ...] [--floor-sigma M]
//                      [--fuse hand [--fusion kalman|thesis] [--clock-offset S] [--training A,B]
//                       [--pattern square|triangle|none] [--alpha A]] --out traj.csv [--json]
//       t,x,y,z in m, z-up world frame, origin at the first sample (the tracker frame with
//       --fuse); the JSON has final_position_m, distance_m, stationary_fraction, method, and with
//       --fuse clock_offset_s, registration_residual_m (and alpha for thesis)
//   ambulo simulate-hand <out> [--shape square|triangle] [--fast] [--blocked F] [--seed N]
//       one simulated chapter-5 session (wrist IMU, hand.csv, labels.csv) plus
//       reference/hand_truth.csv (t,x,y,z: true hand position, tracker frame, IMU clock)
//   ambulo eval orientation <broad-dir | session-root> [--method ...] [--json]
//       BROAD's total/heading/inclination RMSE over movement phases, with VQF's anchors
//   ambulo eval trajectory <xio-dir> [--method ...] [--json]
//       final displacement of the x-io closed-loop walks, with x-io's anchors
//   ambulo eval gaitmap <gaitmap-dir> [--method ...] [--json]
//       stride length and per-stride trajectory error against the gaitmap markers
//   ambulo eval fusion [--seeds N] [--json-file F]
//       chapter-5 simulator: Table 5.1 and Fig. 5.11 (blocking 0–90 %) for IMU, tracker, the
//       thesis complementary filter and the Kalman fusion, with the thesis's anchors
//
// Machine-readable output is one JSON object on stdout; progress and errors go to stderr.
// A failing command throws CLI::RuntimeError(1).
#pragma once

#include <CLI/CLI.hpp>

namespace ambulo::cli::trajectory {

// Adds the subcommands above to `app` (reusing existing "import" and "eval" parents).
void RegisterTrajectoryCommands(CLI::App& app);

}  // namespace ambulo::cli::trajectory
