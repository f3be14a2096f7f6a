#pragma once
// agents.xmf: the XDMF description of agents.h5 for ParaView and VisIt (written when agents.h5 is
// committed).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "io/hdf5_trajectory.hpp"

namespace shoal::sim {

/// Writes `xmf` for the datasets `sets` of the agents.h5 named `file` (in the same folder), of
/// `agents` agents and `frames` frames at `times`.
void write_agents_xdmf(const std::filesystem::path& xmf, const std::string& file, const std::vector<Dataset>& sets,
                       std::uint64_t agents, std::uint64_t frames, const std::vector<double>& times);

}  // namespace shoal::sim
