#pragma once
// The `devices` command (app/commands_devices.cpp).
#include <CLI/CLI.hpp>

namespace shoal::app {

/// Adds `shoal devices [--json]`: its callback prints the survey and ends the process (exit 0).
void add_devices_command(CLI::App& app);

}  // namespace shoal::app
