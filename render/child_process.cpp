#include "render/child_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "render/render_error.hpp"

extern char** environ;

namespace shoal::render {

std::string tool_path(const char* env, const char* tool) {
  const char* v = std::getenv(env);
  return v != nullptr && *v != '\0' ? std::string(v) : std::string(tool);
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, bool pipe_stdin, const std::string& what)
    : what_(what) {
  std::string log_template = (std::filesystem::temp_directory_path() / "shoal-child-XXXXXX").string();
  const int log_fd = mkstemp(log_template.data());
  if (log_fd < 0) throw RenderError("cannot create a log file for " + what + ": " + std::strerror(errno));
  log_ = log_template;
  int fds[2] = {-1, -1};
  if (pipe_stdin && pipe2(fds, O_CLOEXEC) != 0) {
    ::close(log_fd);
    std::filesystem::remove(log_);
    throw RenderError("cannot create a pipe to " + what + ": " + std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (pipe_stdin)
    posix_spawn_file_actions_adddup2(&actions, fds[0], 0);  // dup2 clears CLOEXEC
  else
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, log_fd, 2);
  // The child starts with default SIGPIPE handling and an empty mask, whatever ours are.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, pipe_only;
  sigemptyset(&none);
  sigemptyset(&pipe_only);
  sigaddset(&pipe_only, SIGPIPE);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &pipe_only);
  // Its own process group: a Ctrl-C on the terminal reaches shoal only, which then stops at a
  // step boundary and closes the encoder itself, so the video ends valid and complete.
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  // glibc's posix_spawnp reports a failed exec (missing binary) as its return value.
  const int rc = posix_spawnp(&pid_, args[0], &actions, &attr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  ::close(log_fd);
  if (pipe_stdin) ::close(fds[0]);
  if (rc != 0) {
    if (pipe_stdin) ::close(fds[1]);
    std::filesystem::remove(log_);
    pid_ = -1;
    if (rc == ENOENT)
      throw RenderError(what + " not found: cannot run '" + argv[0] + "' (is it installed and on PATH?)");
    throw RenderError("cannot start " + what + " ('" + argv[0] + "'): " + std::strerror(rc));
  }
  stdin_fd_ = pipe_stdin ? fds[1] : -1;
  if (stdin_fd_ >= 0) fcntl(stdin_fd_, F_SETPIPE_SZ, 1 << 20);  // fewer wakeups per 8 MB frame; best effort
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0) kill();
  close_stdin();
  std::error_code ec;
  std::filesystem::remove(log_, ec);
}

void ChildProcess::close_stdin() {
  if (stdin_fd_ >= 0) ::close(stdin_fd_);
  stdin_fd_ = -1;
}

int ChildProcess::wait() {
  if (pid_ <= 0) return status_;
  int st = 0;
  while (waitpid(pid_, &st, 0) < 0) {
    if (errno != EINTR) {
      pid_ = -1;
      return status_ = 127;
    }
  }
  pid_ = -1;
  status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
  return status_;
}

void ChildProcess::kill() {
  close_stdin();
  if (pid_ > 0) ::kill(pid_, SIGKILL);
  wait();
}

void ChildProcess::write_stdin(const void* bytes, std::size_t size) {
  if (stdin_fd_ < 0) throw RenderError(what_ + ": input already closed");
  // Block SIGPIPE for this thread only, so a dead reader gives EPIPE instead of killing us, and
  // do not touch the process-wide disposition that the application owns.
  sigset_t pipe_set, old_mask, pending;
  sigemptyset(&pipe_set);
  sigaddset(&pipe_set, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &pipe_set, &old_mask);
  sigpending(&pending);
  const bool was_pending = sigismember(&pending, SIGPIPE) == 1;
  const auto* p = static_cast<const char*>(bytes);
  int err = 0;
  while (size > 0) {
    const ssize_t n = ::write(stdin_fd_, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      err = errno;
      break;
    }
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  if (err == EPIPE && !was_pending) {
    const timespec zero{0, 0};
    sigtimedwait(&pipe_set, nullptr, &zero);  // swallow the SIGPIPE our write raised
  }
  pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
  if (err != 0) {
    close_stdin();
    const int code = wait();
    const std::string line = last_error_line();
    throw RenderError(what_ + " stopped reading frames (" + std::strerror(err) + ", exit status " +
                      std::to_string(code) + ")" + (line.empty() ? "" : ": " + line));
  }
}

std::string ChildProcess::last_error_line() const {
  std::ifstream in(log_);
  std::string line, last;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) last = line;
  }
  return last;
}

void run_checked(const std::vector<std::string>& argv, const std::string& what) {
  ChildProcess child(argv, false, what);
  const int code = child.wait();
  if (code != 0) {
    const std::string line = child.last_error_line();
    throw RenderError(what + " failed (exit status " + std::to_string(code) + ")" + (line.empty() ? "" : ": " + line));
  }
}

}  // namespace shoal::render
