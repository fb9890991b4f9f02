// Small helpers for the deploy tests: run a shell command with a time limit and capture its
// output, read files, parse YAML (through Debian's PyYAML, to JSON) and pick free ports.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ambulo::deploy_test {

struct CommandResult {
  int exit_code = -1;  // the command's exit status; 124 when `timeout` killed it
  std::string output;  // stdout and stderr, interleaved
};

// Runs `command` with /bin/bash -c under `timeout --kill-after=10 <timeout_s>`.
CommandResult RunShell(const std::string& command, int timeout_s = 120);

// Single-quotes `s` for bash.
std::string Quote(const std::string& s);

// The whole file; throws std::runtime_error when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

// Every document of a YAML file as JSON (null documents dropped). Uses /usr/bin/python3 with
// PyYAML's safe loader; throws std::runtime_error with the parser's message on failure.
std::vector<nlohmann::json> ParseYamlFile(const std::filesystem::path& path);

// The repository root (compile definition AMBULO_SOURCE_DIR).
std::filesystem::path SourceDir();

// `count` distinct TCP ports on 127.0.0.1 that were free when asked, from one contiguous free
// block chosen at random (so a stack's ports do not collide with the default ones).
std::vector<int> FreePorts(int count);

}  // namespace ambulo::deploy_test
