// The resume verifier of agents.h5 (verify_hdf5_trajectory, io/trajectory_writer.hpp): its reads
// run in a forked child, so a file whose metadata a hard kill left inconsistent can crash the HDF5
// library, never shoal.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "core/input_file.hpp"
#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "io/frame_chain.hpp"
#include "io/hdf5_columns.hpp"
#include "io/trajectory_writer.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// In the child: opens `file` read-only and returns "ok <chain>" or "no <why>".
std::string verify_hdf5_here(const fs::path& file, std::size_t agents, std::uint64_t frames, const std::string& run_id,
                             bool estimates) {
  const std::vector<H5Column> columns = agents_h5_datasets(estimates);
  H5dont_atexit();
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return "no not a readable HDF5 file: " + hdf5_reason();
  // The run id attribute (a file of another run, or of a shoal before run ids, is refused).
  std::string id;
  if (H5Aexists(f, "run_id") > 0) {
    const hid_t a = H5Aopen(f, "run_id", H5P_DEFAULT);
    const hid_t t = a >= 0 ? H5Aget_type(a) : -1;
    const std::size_t len = t >= 0 ? H5Tget_size(t) : 0;
    if (len > 0 && len < 256) {
      std::string buf(len, '\0');
      if (H5Aread(a, t, buf.data()) >= 0) id = buf.substr(0, buf.find('\0'));
    }
    if (t >= 0) H5Tclose(t);
    if (a >= 0) H5Aclose(a);
  }
  if (id != run_id)
    return id.empty() ? "no it records no run id (not written by this run)"
                      : "no it belongs to run " + id + ", the checkpoint to run " + run_id;
  std::vector<hid_t> ids;
  for (const H5Column& c : columns) {
    const hid_t d = H5Dopen2(f, c.name(), H5P_DEFAULT);
    if (d < 0) return std::string("no no dataset /") + c.name();
    ids.push_back(d);
    const hid_t space = H5Dget_space(d);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    const hid_t type = H5Dget_type(d);
    const std::size_t size = type >= 0 ? H5Tget_size(type) : 0;
    if (type >= 0) H5Tclose(type);
    if (rank != (c.per_agent ? 2 : 1) || (c.per_agent && dims[1] != agents) || size != c.size())
      return std::string("no /") + c.name() + " has the wrong shape or type";
    if (dims[0] < frames)
      return std::string("no /") + c.name() + " has " + std::to_string(dims[0]) + " frames, the checkpoint recorded " +
             std::to_string(frames);
  }
  const hsize_t n = agents;
  std::size_t frame_bytes = 16;
  for (const H5Column& c : columns) frame_bytes += c.per_agent ? n * c.size() : 0;
  const hsize_t block = std::max<hsize_t>(1, (hsize_t{64} << 20) / frame_bytes);
  std::vector<std::vector<std::uint8_t>> buf(ids.size());
  Chain chain = chain_start();
  for (hsize_t f0 = 0; f0 < frames; f0 += block) {
    const hsize_t k = std::min<hsize_t>(block, frames - f0);
    for (std::size_t d = 0; d < ids.size(); ++d) {
      const H5Column& c = columns[d];
      buf[d].resize(static_cast<std::size_t>(k * (c.per_agent ? n : 1)) * c.size());
      const hid_t file_space = H5Dget_space(ids[d]);
      const hsize_t start[2] = {f0, 0}, cnt[2] = {k, n};
      herr_t r = H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, cnt, nullptr);
      const hid_t mem = H5Screate_simple(c.per_agent ? 2 : 1, cnt, nullptr);
      const hid_t type = native_type(c.column->type);
      if (r >= 0 && mem >= 0 && !buf[d].empty()) r = H5Dread(ids[d], type, mem, file_space, H5P_DEFAULT, buf[d].data());
      if (mem >= 0) H5Sclose(mem);
      H5Sclose(file_space);
      if (r < 0 || mem < 0) return std::string("no /") + c.name() + " cannot be read: " + hdf5_reason();
    }
    for (hsize_t i = 0; i < k; ++i) {
      double t;
      std::int64_t step;
      std::memcpy(&t, buf[0].data() + i * 8, 8);
      std::memcpy(&step, buf[1].data() + i * 8, 8);
      chain = chain_next(chain, t, step, ids.size(), [&](std::size_t d) {
        const std::size_t row = static_cast<std::size_t>(n) * columns[d].size();
        return std::pair<const void*, std::size_t>(buf[d].data() + i * row, row);
      });
    }
  }
  for (const hid_t d : ids) H5Dclose(d);
  H5Fclose(f);
  return "ok " + chain_hex(chain);
}

}  // namespace

std::string verify_hdf5_trajectory(const fs::path& file, std::size_t agents, std::uint64_t frames,
                                   const std::string& run_id, const std::string& chain, bool estimates) {
  const std::string refused = "; not resumed, the folder is left as it was";
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    const int e = errno;
    throw OutputError(file.string() + ": cannot check it: pipe: " + std::strerror(e));
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw OutputError(file.string() + ": cannot check it: fork: " + std::strerror(e));
  }
  if (pid == 0) {
    ::close(fds[0]);
    ::signal(SIGALRM, SIG_DFL);
    ::alarm(900);  // damaged metadata that makes the library loop forever ends here
    std::string msg;
    try {
      msg = verify_hdf5_here(file, agents, frames, run_id, estimates);
    } catch (const std::exception& e) {
      msg = std::string("no ") + e.what();
    } catch (...) {
      msg = "no unknown error";
    }
    const char* p = msg.data();
    std::size_t left = msg.size();
    while (left > 0) {
      const ssize_t w = ::write(fds[1], p, left);
      if (w <= 0) break;
      p += w;
      left -= static_cast<std::size_t>(w);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string msg;
  char buf[4096];
  for (;;) {
    const ssize_t r = ::read(fds[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    msg.append(buf, static_cast<std::size_t>(r));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status))
    throw CheckpointError(escape_control(
        file.string() + ": cannot resume: reading it crashed the HDF5 library (signal " +
        std::to_string(WTERMSIG(status)) + "): its metadata was damaged, by a hard kill or by hand" + refused));
  if (msg.rfind("ok ", 0) != 0)
    throw CheckpointError(escape_control(file.string() + ": cannot resume: " +
                                         (msg.size() > 3 ? msg.substr(3) : std::string("its check failed")) + refused));
  const std::string got = msg.substr(3);
  if (got != chain)
    throw CheckpointError(file.string() + ": cannot resume: its first " + std::to_string(frames) +
                          " frames differ from what the checkpoint recorded (a checkpoint of another run, or frames "
                          "damaged after it)" +
                          refused);
  return got;
}

}  // namespace shoal::sim
