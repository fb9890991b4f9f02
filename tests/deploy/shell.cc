#include "tests/deploy/shell.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace ambulo::deploy_test {

CommandResult RunShell(const std::string& command, int timeout_s) {
  const std::string wrapped = "timeout --kill-after=10 " + std::to_string(timeout_s) +
                              " /bin/bash -c " + Quote(command) + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(wrapped.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("popen failed for: " + command);
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<nlohmann::json> ParseYamlFile(const std::filesystem::path& path) {
  const CommandResult r = RunShell(
      "/usr/bin/python3 -c 'import json, sys, yaml; "
      "json.dump([d for d in yaml.safe_load_all(open(sys.argv[1])) if d is not None], sys.stdout)' " +
          Quote(path.string()),
      60);
  if (r.exit_code != 0) {
    throw std::runtime_error("YAML parse of " + path.string() + " failed (needs /usr/bin/python3 with "
                             "python3-yaml): " + r.output);
  }
  const nlohmann::json docs = nlohmann::json::parse(r.output);
  return docs.get<std::vector<nlohmann::json>>();
}

std::filesystem::path SourceDir() { return AMBULO_SOURCE_DIR; }

namespace {
bool PortFree(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  close(fd);
  return ok;
}
}  // namespace

std::vector<int> FreePorts(int count) {
  std::random_device seed;
  std::mt19937 rng(seed());
  // Below the kernel's ephemeral range (32768+), above the defaults of docs/development.md.
  std::uniform_int_distribution<int> pick(20000, 32000 - count);
  for (int attempt = 0; attempt < 200; ++attempt) {
    const int first = pick(rng);
    std::vector<int> ports;
    for (int p = first; p < first + count && PortFree(p); ++p) ports.push_back(p);
    if (static_cast<int>(ports.size()) == count) return ports;
  }
  throw std::runtime_error("no block of free ports found");
}

}  // namespace ambulo::deploy_test
