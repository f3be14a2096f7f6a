// shoal devices: the EGL devices and platforms this machine offers, with what the GPU backend
// needs of each (GL 4.3 core, fp64, limits) and the fp64 probe's verdict; --json for scripts.
#include "app/commands_devices.hpp"

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>

#ifdef SHOAL_HAVE_GPU
#include "gpu/devices.hpp"
#endif

namespace shoal::app {

void add_devices_command(CLI::App& app) {
  auto json = std::make_shared<bool>(false);
  CLI::App* devices = app.add_subcommand(
      "devices", "list the EGL devices and platforms, their GL strings, fp64 support, limits and fp64 probe");
  devices->add_flag("--json", *json, "print one JSON document");
  devices->callback([json] {
#ifdef SHOAL_HAVE_GPU
    const auto reports = gpu::survey_devices();
    const std::string text = *json ? gpu::devices_json(reports) : gpu::devices_text(reports);
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
    // The command's work is done in its callback; the run commands' dispatch after parsing does
    // not know it (app/commands_user.cpp's list), so it ends the process here.
    std::exit(0);
#else
    throw std::runtime_error("shoal devices: this build has no GPU backend");
#endif
  });
}

}  // namespace shoal::app
