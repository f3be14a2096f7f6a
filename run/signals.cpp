#include "run/signals.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace shoal::sim {

namespace {

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_signals = 0;  // stop signals received so far
// Where an aborted stop records itself (set before the run; read by the handler only).
char g_record_dir[4096] = {};
// The run's id, for the aborted record (set when the run starts).
char g_run_id[40] = {};
// Seconds an orderly stop may take before it is aborted (SHOAL_STOP_TIMEOUT overrides).
unsigned g_stop_seconds = 300;

// Async-signal-safe: writes `s` to fd.
void put(int fd, const char* s) {
  std::size_t n = 0;
  while (s[n] != '\0') ++n;
  while (n > 0) {
    const ssize_t w = ::write(fd, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

// The orderly stop is abandoned (a third signal, or it took too long): record that in run.json
// with async-signal-safe calls only (open, write, rename), say so on stderr, and exit at once.
[[noreturn]] void abort_stop(bool timed_out) {
  const int first = g_stop != 0 ? static_cast<int>(g_stop) : SIGTERM;
  const char* sig = first == SIGINT ? "SIGINT" : "SIGTERM";
  const char* why = timed_out ? "the orderly stop took too long" : "a third signal during the orderly stop";
  if (g_record_dir[0] != '\0') {
    char tmp[4200], fin[4200];
    std::size_t n = 0;
    while (g_record_dir[n] != '\0' && n < 4096) ++n;
    for (std::size_t i = 0; i < n; ++i) tmp[i] = fin[i] = g_record_dir[i];
    const char* t = "/run.json.aborted.partial";
    const char* f = "/run.json";
    std::size_t i = 0;
    for (; t[i] != '\0'; ++i) tmp[n + i] = t[i];
    tmp[n + i] = '\0';
    for (i = 0; f[i] != '\0'; ++i) fin[n + i] = f[i];
    fin[n + i] = '\0';
    const int fd = ::open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd >= 0) {
      put(fd, "{\n  \"status\": \"aborted\",\n  \"signal\": \"");
      put(fd, sig);
      put(fd, "\",\n  \"run_id\": \"");
      put(fd, g_run_id);
      put(fd, "\",\n  \"abort_reason\": \"");
      put(fd, why);
      put(fd,
          "\",\n  \"note\": \"outputs not completed are left under their .partial names; checkpoint.bin, "
          "if present, is the last one written before the stop\"\n}\n");
      ::fsync(fd);
      ::close(fd);
      ::rename(tmp, fin);
    }
  }
  put(2, "shoal: error: stop aborted (");
  put(2, why);
  put(2, "); run.json records it\n");
  ::_exit(128 + first);
}

extern "C" void on_stop_signal(int sig) {
  const int n = g_signals + 1;
  g_signals = n;
  if (n == 1) {
    g_stop = sig;
    ::alarm(g_stop_seconds);  // a stop that hangs is aborted, and recorded
    // Said after the alarm is armed: whoever reads this line knows the stop timer runs.
    put(2, sig == SIGINT ? "shoal: SIGINT" : "shoal: SIGTERM");
    put(2, " received: stopping at the next step boundary (a third signal aborts)\n");
    return;
  }
  if (n == 2) return;  // absorbed: GNU timeout, systemd and impatient users send a second one
  abort_stop(false);
}

extern "C" void on_stop_timeout(int) {
  if (g_signals > 0) abort_stop(true);
}

}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaddset(&sa.sa_mask, SIGINT);  // one handler at a time: the count stays exact
  sigaddset(&sa.sa_mask, SIGTERM);
  // The first SIGINT/SIGTERM asks for an orderly stop, a second is absorbed, a third (or a stop
  // longer than SHOAL_STOP_TIMEOUT seconds, default 300) aborts and records it in run.json
  // (docs/robustness.md, "Nothing lost"). SA_RESTART: writes in progress are not cut short.
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  struct sigaction alarm_sa {};
  alarm_sa.sa_handler = on_stop_timeout;
  sigemptyset(&alarm_sa.sa_mask);
  alarm_sa.sa_flags = SA_RESTART;
  sigaction(SIGALRM, &alarm_sa, nullptr);
  if (const char* t = std::getenv("SHOAL_STOP_TIMEOUT"); t != nullptr && *t != '\0') {
    const long v = std::strtol(t, nullptr, 10);
    if (v > 0 && v < 100000) g_stop_seconds = static_cast<unsigned>(v);
  }
  std::signal(SIGXFSZ, SIG_IGN);
}

void set_stop_record_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  const std::string d = std::filesystem::absolute(dir, ec).string();
  if (d.size() < sizeof g_record_dir) {
    std::memcpy(g_record_dir, d.c_str(), d.size() + 1);
  }
}

int stop_signal() { return g_stop; }

void request_stop(int signal) { g_stop = signal; }

void set_stop_record_run_id(const std::string& run_id) {
  std::snprintf(g_run_id, sizeof g_run_id, "%s", run_id.c_str());
}

}  // namespace shoal::sim
