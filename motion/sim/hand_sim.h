// The chapter-5 experiment as a simulator with exact ground truth (thesis ch. 5 §IV, issue 6):
// a wrist IMU and a Leap-style hand tracker watching the hand trace shapes on the box top.
//
// Script of one session (times for normal speed):
//   rest 2.5 s on the first corner of the training square -> three taps (0.25 s lift of 8 cm,
//   0.12 s down, 0.45 s on the box) -> rest 1 s -> training: three 20 cm squares at normal speed
//   (label "training") -> rest, move to the task's first corner -> the task: `repetitions`
//   drawings of the shape (label "draw_<shape>[_fast]") -> rest, move back -> three taps -> rest.
//   Normal speed: each side is a minimum-jerk stroke of 0.9 s followed by a 0.3 s pause at the
//   corner. Fast: 0.35 s strokes overlapping by 35 % (corners rounded, the hand never stops), so
//   a zero-velocity detector finds no stance during the task, as in the thesis's fast drawings.
//   The traced path wobbles ±2 mm around the ideal shape (a human hand), and the wrist rotates
//   by ±10° around the fixed but arbitrary IMU mounting.
// The tracker (frame: y up, origin at the device; the shapes are centred above it at
// box_height_m): irregular frame intervals (uniform in [1/max_rate, 1/min_rate]), its own clock
// (t_tracker = t_imu − clock_offset_s), confidence varying smoothly in [0.6, 1] with position
// jitter sigma = tracker_jitter_m / confidence, short low-confidence glitches (jumps of a few cm,
// confidence 0.05–0.3, some above the thesis's 0.1 gate), and blocking: during the task,
// intervals of 0.3–1.5 s with confidence 0 covering `blocked_fraction` of it (the thesis's
// "setting a portion of the confidence score to zero").
// The IMU: 200 Hz, specific force and body rate by central differences of the analytic pose,
// constant bias and white noise per axis.
//
// Pure and deterministic: the same parameters give the same session; each noise source has its
// own random stream, so changing blocked_fraction changes only the blocking.
#pragma once

#include <cstdint>
#include <limits>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::sim {

enum class DrawShape { kSquare, kTriangle };
std::string_view DrawShapeName(DrawShape s);  // "square", "triangle"

struct HandSimParams {
  std::uint64_t seed = 1;
  DrawShape shape = DrawShape::kSquare;
  bool fast = false;
  int repetitions = 10;
  double side_m = 0.2;
  double box_height_m = 0.12;       // drawing plane above the tracker origin (along +y)
  double imu_rate_hz = 200.0;
  double tracker_min_rate_hz = 30.0;
  double tracker_max_rate_hz = 120.0;
  double tracker_jitter_m = 0.0015; // at confidence 1
  // NaN: drawn from the seed in [-4, 0.5] s.
  double clock_offset_s = std::numeric_limits<double>::quiet_NaN();
  double glitch_rate_hz = 0.3;
  double glitch_size_m = 0.04;
  double blocked_fraction = 0.0;    // [0, 0.95]
  double block_min_s = 0.3;
  double block_max_s = 1.5;
  double trace_wobble_m = 0.002;
  double wrist_rotation_deg = 10.0;
  // IMU errors (1σ).
  double acc_noise_mps2 = 0.02;
  double gyro_noise_rps = 0.003;
  double acc_bias_mps2 = 0.05;
  double gyro_bias_rps = 0.005;
};

struct HandSimulation {
  Session session;                        // imu "wrist" (right_wrist), hand.csv, labels.csv
  std::vector<Eigen::Vector3d> truth_m;   // true wrist position per IMU frame, tracker frame
  std::vector<Eigen::Vector3d> pattern;   // the task's ideal shape (tracker frame)
  std::vector<Eigen::Vector3d> training_pattern;  // the training square
  double clock_offset_s = 0.0;            // t_imu = t_tracker + clock_offset_s
  double training_start_s = 0.0, training_end_s = 0.0;  // IMU clock
  double task_start_s = 0.0, task_end_s = 0.0;
  double blocked_fraction = 0.0;          // achieved, of the task's duration
};

// INVALID_ARGUMENT for out-of-range parameters.
StatusOr<HandSimulation> SimulateHandSession(const HandSimParams& params);

}  // namespace ambulo::motion::sim
