// Background processes for `ambulo up` / `ambulo down`: start detached (own session, output to a
// log file), check liveness, stop with SIGTERM then SIGKILL.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::cli {

// The directory holding the running executable (/proc/self/exe); the stack's binaries live
// next to `ambulo`.
std::filesystem::path ExecutableDir();

// Starts argv[0] with setsid(), stdin from /dev/null, stdout and stderr appended to `log`.
// Returns the pid. The child is not waited for (it outlives the caller).
motion::StatusOr<pid_t> SpawnDetached(const std::vector<std::string>& argv,
                                      const std::filesystem::path& log);

// True if `pid` exists and is not a zombie; if `exe_name` is non-empty, also that its
// /proc/<pid>/cmdline starts with a path ending in `exe_name` (guards against pid reuse).
bool IsAlive(pid_t pid, const std::string& exe_name = "");

// Reaps `pid` if it is our exited child (no-op otherwise). True if it had exited.
bool ReapIfExited(pid_t pid);

// SIGTERM, wait up to `grace`, then SIGKILL and wait up to 5 s. OK if the process is gone
// (including when it was not running at all).
motion::Status Terminate(pid_t pid, const std::string& exe_name, std::chrono::milliseconds grace);

// True if 127.0.0.1:port can be bound right now.
bool PortIsFree(int port);

}  // namespace ambulo::cli
