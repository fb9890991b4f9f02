// Small helpers shared by the CLI's command libraries: error exit, parent subcommands that
// several libraries extend ("import", "train", "eval"), whole-file reads and writes.
#pragma once

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>

#include <algorithm>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>

#include "motion/core/status.h"

namespace ambulo::cli {

// Prints the status on stderr and ends the command with exit code 1.
[[noreturn]] inline void Fail(const motion::Status& st) {
  std::cerr << "error: " << st.ToString() << "\n";
  throw CLI::RuntimeError(1);
}

template <typename T>
T OrFail(motion::StatusOr<T> v) {
  if (!v.ok()) Fail(v.status());
  return std::move(v).value();
}

// The subcommand `name` of `app`, created (requiring one subcommand) if no library added it yet.
inline CLI::App* Parent(CLI::App& app, const std::string& name, const std::string& description) {
  for (CLI::App* sub : app.get_subcommands({})) {
    if (sub->get_name() == name) return sub;
  }
  CLI::App* sub = app.add_subcommand(name, description);
  sub->require_subcommand(1);
  return sub;
}

inline motion::StatusOr<std::string> ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return motion::NotFound("cannot open " + path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline motion::Status WriteFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return motion::NotFound("cannot write " + path.string());
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return motion::Internal("write failed: " + path.string());
  return motion::Status::Ok();
}

// Every session directory (a folder with session.json) at or under `root`, in path order: a single
// session, a flat folder of sessions, or a tree such as `ambulo simulate`'s <patient>/<session>.
inline motion::StatusOr<std::vector<std::filesystem::path>> FindSessionDirs(
    const std::filesystem::path& root) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return motion::NotFound(root.string() + " is not a directory");
  std::vector<fs::path> dirs;
  if (fs::exists(root / "session.json")) dirs.push_back(root);
  for (fs::recursive_directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_directory() && fs::exists(it->path() / "session.json")) dirs.push_back(it->path());
  }
  if (ec) return motion::NotFound(root.string() + ": " + ec.message());
  std::sort(dirs.begin(), dirs.end());
  if (dirs.empty()) return motion::NotFound("no session directories under " + root.string());
  return dirs;
}

}  // namespace ambulo::cli
