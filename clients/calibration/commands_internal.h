// Helpers shared by the calibration command files (not installed).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>

#include "motion/core/status.h"

namespace ambulo::cli::calibration {

// "1,2,3" -> {1, 2, 3}; fails unless exactly `n` finite numbers.
motion::StatusOr<std::vector<double>> ParseNumbers(const std::string& text, std::size_t n,
                                                   const std::string& what);
// "w,x,y,z" -> quaternion (not normalized; callers check the norm).
motion::StatusOr<Eigen::Quaterniond> ParseQuaternion(const std::string& text, const std::string& what);
// Prints "error: <status>" to stderr and throws CLI::RuntimeError(1).
[[noreturn]] void Fail(const motion::Status& status);
// The subcommand `name` of `app`, created when absent.
CLI::App* Parent(CLI::App& app, const std::string& name, const std::string& description);

void RegisterEvalCommands(CLI::App* eval);

}  // namespace ambulo::cli::calibration
