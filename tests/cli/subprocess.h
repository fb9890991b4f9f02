// Running the real binaries from tests: synchronously with captured stdout, or in the background.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace ambulo::cli::testing {

struct RunResult {
  int exit_code = -1;  // 128 + signal if killed
  std::string out;     // stdout
  std::string err;     // stderr
};

inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A child process with stdout/stderr going to files in `dir`.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::filesystem::path& dir,
        const std::string& tag) {
    static int counter = 0;
    const std::string base = tag + "." + std::to_string(++counter);
    out_ = dir / (base + ".out");
    err_ = dir / (base + ".err");
    std::vector<std::string> copy = argv;
    std::vector<char*> cargv;
    for (auto& a : copy) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      const int o = ::open(out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int n = ::open("/dev/null", O_RDONLY);
      ::dup2(n, 0);
      ::dup2(o, 1);
      ::dup2(e, 2);
      ::execv(cargv[0], cargv.data());
      ::_exit(127);
    }
  }
  ~Child() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      Wait();
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  bool Running() {
    if (waited_) return false;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      waited_ = true;
      exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return false;
    }
    return true;
  }
  void Kill(int sig = SIGKILL) {
    if (!waited_) ::kill(pid_, sig);
  }
  RunResult Wait() {
    if (!waited_) {
      int status = 0;
      while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
      }
      waited_ = true;
      exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    return {exit_code_, Slurp(out_), Slurp(err_)};
  }
  std::string Stderr() const { return Slurp(err_); }

 private:
  pid_t pid_ = -1;
  bool waited_ = false;
  int exit_code_ = -1;
  std::filesystem::path out_, err_;
};

inline RunResult Run(const std::vector<std::string>& argv, const std::filesystem::path& dir,
                     const std::string& tag = "run") {
  Child c(argv, dir, tag);
  return c.Wait();
}

}  // namespace ambulo::cli::testing
