// A bus_peer process (tests/integration/tools/bus_peer.cpp) for the bus tests: started with its
// arguments, read line by line, written to, stopped cleanly (stdin EOF: the peer deletes its
// entities) or killed. The peer exits when its stdin closes, so it cannot outlive a test that
// crashes. One helper for every bus test (bus_contract_test,
// bus_ownership_test).
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace tandem::test {

class Peer {
 public:
  /// bus_peer of this build (TANDEM_TEST_BIN_DIR) with `args`.
  explicit Peer(const std::vector<std::string>& args, const std::string& program = std::string(TANDEM_TEST_BIN_DIR) + "/bus_peer") {
    // Close-on-exec: a later peer must not inherit this one's stdin, or closing it would not
    // reach this peer as end of file.
    int in[2], out[2];
    if (pipe2(in, O_CLOEXEC) != 0 || pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      dup2(in[0], STDIN_FILENO);
      dup2(out[1], STDOUT_FILENO);
      close(in[0]), close(in[1]), close(out[0]), close(out[1]);
      std::vector<char*> argv{const_cast<char*>(program.c_str())};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(program.c_str(), argv.data());
      _exit(127);
    }
    close(in[0]);
    close(out[1]);
    stdin_ = in[1];
    stdout_ = out[0];
  }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;
  ~Peer() { stop(); }

  /// The next stdout line, or nothing after the timeout / at end of output.
  std::optional<std::string> line(std::chrono::milliseconds timeout) {
    using namespace std::chrono_literals;
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto pos = buffer_.find('\n'); pos != std::string::npos) {
        std::string got = buffer_.substr(0, pos);
        buffer_.erase(0, pos + 1);
        output_ += got + "\n";
        return got;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      if (left <= 0ms || stdout_ < 0) return std::nullopt;
      pollfd fd{stdout_, POLLIN, 0};
      if (poll(&fd, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[4096];
      const ssize_t n = read(stdout_, buf, sizeof buf);
      if (n <= 0) return std::nullopt;
      buffer_.append(buf, static_cast<std::size_t>(n));
    }
  }
  /// Reads lines until one equals `want`; false on timeout or end of output.
  bool wait_for_line(const std::string& want, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      auto got = line(std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now()));
      if (!got) return false;
      if (*got == want) return true;
    }
    return false;
  }
  /// Every line read so far (for failure messages).
  const std::string& output() const { return output_; }
  /// One line to the peer's stdin (bus_peer pub takes "strength N").
  void send(const std::string& text) {
    const std::string l = text + "\n";
    if (stdin_ < 0 || write(stdin_, l.data(), l.size()) != static_cast<ssize_t>(l.size())) {
      throw std::runtime_error("cannot write to the peer's stdin");
    }
  }
  void kill_hard() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }
  /// Clean exit: stdin EOF, then SIGTERM after 3 s, SIGKILL after 5 s; returns the wait status.
  int stop() {
    using namespace std::chrono_literals;
    if (stdin_ >= 0) close(stdin_), stdin_ = -1;
    int status = -1;
    if (pid_ > 0) {
      const auto start = std::chrono::steady_clock::now();
      bool termed = false;
      while (waitpid(pid_, &status, WNOHANG) == 0) {
        const auto waited = std::chrono::steady_clock::now() - start;
        if (waited > 5s) {
          ::kill(pid_, SIGKILL);
          waitpid(pid_, &status, 0);
          break;
        }
        if (waited > 3s && !termed) ::kill(pid_, SIGTERM), termed = true;
        std::this_thread::sleep_for(5ms);
      }
      pid_ = -1;
    }
    if (stdout_ >= 0) close(stdout_), stdout_ = -1;
    return status;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int stdin_ = -1;
  int stdout_ = -1;
  std::string buffer_;
  std::string output_;
};

}  // namespace tandem::test
