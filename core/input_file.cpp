#include "core/input_file.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>

namespace shoal::sim {

namespace {

const char* type_name(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string mib(std::uint64_t b) {
  if (b >= (1ull << 20) && b % (1ull << 20) == 0) return std::to_string(b >> 20) + " MiB";
  return std::to_string(b) + " bytes";
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string read_input_file(const std::filesystem::path& path, std::string_view what, std::uint64_t limit) {
  const std::string p = escape_control(path.string());
  const std::string w(what);
  Fd f;
  // O_NONBLOCK: opening a FIFO with no writer returns at once (and is refused below).
  f.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (f.fd < 0) {
    const int e = errno;
    if (e == ENOENT) throw InputFileError(p + ": no such " + w);
    throw InputFileError(p + ": cannot open " + w + ": " + std::strerror(e));
  }
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) throw InputFileError(p + ": cannot read " + w + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw InputFileError(p + ": " + w + " is " + type_name(st.st_mode) + ", not a regular file");
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > limit) throw InputFileError(p + ": " + w + " has " + mib(size) + ", more than the limit of " + mib(limit));
  // Back to blocking reads for a regular file (O_NONBLOCK has no effect there, but be plain).
  const int flags = ::fcntl(f.fd, F_GETFL);
  if (flags >= 0) (void)::fcntl(f.fd, F_SETFL, flags & ~O_NONBLOCK);
  std::string out;
  try {
    out.resize(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    throw InputFileError(p + ": cannot read " + w + ": out of memory for its " + mib(size) +
                         " (raise the memory limit, ulimit -v)");
  }
  std::size_t at = 0;
  // Read until end of file; a file that grows while we read is cut off at limit + 1 and refused.
  while (true) {
    if (at == out.size()) {
      if (out.size() > limit) break;
      try {
        out.resize(std::min<std::uint64_t>(limit + 1, std::max<std::uint64_t>(out.size() * 2, 4096)));
      } catch (const std::bad_alloc&) {
        throw InputFileError(p + ": cannot read " + w + ": out of memory (raise the memory limit, ulimit -v)");
      }
    }
    const ssize_t n = ::read(f.fd, out.data() + at, out.size() - at);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputFileError(p + ": cannot read " + w + ": " + std::strerror(errno));
    }
    if (n == 0) break;
    at += static_cast<std::size_t>(n);
  }
  out.resize(at);
  if (out.size() > limit) throw InputFileError(p + ": " + w + " grew past the limit of " + mib(limit) + " while read");
  return out;
}

bool has_control_character(std::string_view s) {
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) return true;
  }
  return false;
}

std::string escape_control(std::string_view m) {
  std::string out;
  out.reserve(m.size());
  for (const char c : m) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n')
      out += "\\n";
    else if (c == '\r')
      out += "\\r";
    else if (c == '\t')
      out += "\\t";
    else if (u < 0x20 || u == 0x7f) {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[u >> 4];
      out += hex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

std::string path_problem(std::string_view what, std::string_view path) {
  if (path.empty()) return std::string(what) + ": empty path";
  if (has_control_character(path))
    return std::string(what) + " " + escape_control(path) +
           ": the path contains a control character (newline, tab, ...); not used";
  return {};
}

std::uint64_t physical_memory_bytes() {
  return static_cast<std::uint64_t>(sysconf(_SC_PHYS_PAGES)) * static_cast<std::uint64_t>(sysconf(_SC_PAGE_SIZE));
}

std::uint64_t address_space_limit_bytes() {
  struct rlimit r {};
  if (::getrlimit(RLIMIT_AS, &r) != 0 || r.rlim_cur == RLIM_INFINITY) return 0;
  return static_cast<std::uint64_t>(r.rlim_cur);
}

}  // namespace shoal::sim
