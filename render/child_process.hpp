#pragma once
// Child processes for ffmpeg and gnuplot: spawned from PATH with posix_spawnp (so a missing binary
// is an error code, not a forked child that dies), stderr captured in a log for the error line.
#include <sys/types.h>
#include <filesystem>
#include <string>
#include <vector>

namespace shoal::render {

/// A running child. Not copyable; the destructor kills and reaps a child still running.
class ChildProcess {
 public:
  /// Starts argv (argv[0] looked up on PATH). With `pipe_stdin`, stdin() is the write end of a
  /// pipe to the child's stdin; otherwise the child reads /dev/null. The child's stdout goes to
  /// /dev/null and its stderr to a temporary log. Throws RenderError ("<what> not found" when
  /// the binary is missing).
  ChildProcess(const std::vector<std::string>& argv, bool pipe_stdin, const std::string& what);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// Write end of the child's stdin pipe (-1 without one, or after close_stdin()).
  int stdin_fd() const { return stdin_fd_; }
  /// Closes our end of the stdin pipe, so the child sees end of input.
  void close_stdin();
  /// Writes all of `bytes` to the child's stdin; SIGPIPE is blocked around the write and a dead
  /// child becomes a RenderError carrying its exit status and last stderr line.
  void write_stdin(const void* bytes, std::size_t size);
  /// Waits for the child; returns its exit code, or 128 + signal number.
  int wait();
  /// Sends SIGKILL and reaps the child (abort path).
  void kill();
  /// The last non-empty line the child wrote to stderr (for error messages).
  std::string last_error_line() const;
  /// What the child is, as named in errors ("ffmpeg").
  const std::string& what() const { return what_; }

 private:
  pid_t pid_ = -1;
  int stdin_fd_ = -1;
  int status_ = -1;  // exit code once reaped
  std::filesystem::path log_;
  std::string what_;
};

/// Runs argv to completion (stdin /dev/null); throws RenderError naming `what` unless it exits 0.
void run_checked(const std::vector<std::string>& argv, const std::string& what);

/// The binary to run for `tool`: the environment variable `env` if set, else `tool`.
std::string tool_path(const char* env, const char* tool);

}  // namespace shoal::render
