// Shared by the server tests that run pitlane-server as a real process: a child process whose
// stderr and stdout are read through pipes (to find the "listening on" line and the log).
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace pitlane::test {

// A child process with its stderr (and stdout) read through pipes.
class Process {
 public:
  explicit Process(std::vector<std::string> args, const std::string& stdin_text = "") {
    int err[2], out[2], in[2];
    EXPECT_EQ(pipe(err), 0);
    EXPECT_EQ(pipe(out), 0);
    EXPECT_EQ(pipe(in), 0);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(in[0], 0);
      dup2(out[1], 1);
      dup2(err[1], 2);
      for (int fd : {err[0], err[1], out[0], out[1], in[0], in[1]}) close(fd);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(err[1]);
    close(out[1]);
    close(in[0]);
    err_ = err[0];
    out_ = out[0];
    if (!stdin_text.empty()) (void)!write(in[1], stdin_text.data(), stdin_text.size());
    close(in[1]);
    fcntl(err_, F_SETFL, O_NONBLOCK);
    fcntl(out_, F_SETFL, O_NONBLOCK);
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    close(err_);
    close(out_);
  }

  // Reads stderr until `pattern` matches a line (or the timeout); returns the first group.
  std::string wait_for(const std::string& pattern, double seconds = 10) {
    const std::regex re(pattern);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    std::size_t scanned = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      drain();
      std::size_t nl;
      while ((nl = err_text_.find('\n', scanned)) != std::string::npos) {
        std::smatch m;
        const std::string line = err_text_.substr(scanned, nl - scanned);
        scanned = nl + 1;
        if (std::regex_search(line, m, re)) return m.size() > 1 ? m[1].str() : m[0].str();
      }
      pollfd p{err_, POLLIN, 0};
      poll(&p, 1, 20);
    }
    ADD_FAILURE() << "no line matching '" << pattern << "' in:\n" << err_text_;
    return "";
  }

  int wait_exit(double seconds = 10) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      drain();
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        drain();
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "the process did not exit";
    return -1;
  }

  void signal(int sig) { kill(pid_, sig); }
  const std::string& err() const { return err_text_; }
  const std::string& out() const { return out_text_; }
  pid_t pid() const { return pid_; }

  // Reads what the child wrote so far: a child that logs a lot must be drained, or it blocks on a
  // full pipe.
  void drain() {
    char buf[4096];
    ssize_t n;
    while ((n = read(err_, buf, sizeof buf)) > 0) err_text_.append(buf, static_cast<std::size_t>(n));
    while ((n = read(out_, buf, sizeof buf)) > 0) out_text_.append(buf, static_cast<std::size_t>(n));
  }

 private:
  pid_t pid_ = -1;
  int err_ = -1, out_ = -1;
  bool exited_ = false;
  std::string err_text_, out_text_;
};

// The line pitlane-server prints once it listens; its group is the port.
inline const std::string kListening = R"(listening on http://127\.0\.0\.1:(\d+)/)";

}  // namespace pitlane::test
