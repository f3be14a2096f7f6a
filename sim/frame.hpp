#pragma once
// What a renderer needs of one instant of a run. sim fills it; render/ reads it. Views point
// into the live FleetState and are valid only during the observer call that receives them.
#include <cstdint>
#include <functional>
#include <optional>
#include <span>

#include "kernels/fleet_summary.hpp"

namespace shoal::sim {

class DeviceAgents;

/// Agents per mode at one instant.
struct ModeCounts {
  std::int64_t forage = 0, evade = 0, captured = 0;
};

/// What a renderer reads of a device frame's agents in host memory (FrameView::host): the poses
/// and modes always, these columns when asked.
struct FrameNeeds {
  bool speeds = false;      ///< u1
  bool references = false;  ///< xd, yd
  bool estimates = false;   ///< wf, wp
  bool neighbors = false;   ///< the neighbour rows
};

/// One instant of the run, as the renderer sees it.
struct FrameView {
  double t = 0;                             ///< simulated time, s
  std::int64_t step = 0;                    ///< navigation step index
  std::span<const double> x, y, theta;      ///< agent poses, m, rad
  std::span<const std::uint8_t> mode;       ///< kernels::Mode per agent
  std::span<const double> u1;               ///< forward speed per agent, m/s (colour by speed; may be empty)
  std::span<const double> xd, yd;           ///< reference positions, m (colour by tracking error; may be empty)
  std::span<const double> wf_x, wf_y;       ///< food estimates w^f_k (4.4), m (colour by estimate error; may be empty)
  std::span<const double> wp_x, wp_y;       ///< predator estimates w^p_k (4.4), m (may be empty)
  std::span<const std::int32_t> neighbors;  ///< N_max entries per agent (-1 = none); may be empty
  std::int32_t max_neighbors = 0;           ///< stride of `neighbors`
  bool has_predator = false;
  double predator_x = 0, predator_y = 0, predator_theta = 0;  ///< m, rad
  bool has_food = false;
  double food_x = 0, food_y = 0;  ///< m
  double r_p = 0;                 ///< predator radius, m (rings at r_p and 2 r_p)
  ModeCounts counts;
  std::int64_t captures = 0;  ///< captures so far
  /// What the cameras read of the agents, when the frame's maker computed it (on the device, for a
  /// device frame); empty: summarize(*this) from the columns.
  std::optional<kernels::SummaryPart> summary;
  /// Set when the agents' columns are in device memory (the GPU backend, an observer that asked
  /// for it): then every agent column here (x, y, theta, mode, u1, ...; neighbors is empty)
  /// holds the last readback, not this instant; summary and counts are current, and the renderer
  /// fills its instances through `device` (sim/backend.hpp). `host` gives this instant with the
  /// columns it is asked for read back (the others stale), for what cannot be drawn from the
  /// device (density, trails, links, colours by value, capture rings).
  const DeviceAgents* device = nullptr;
  std::function<FrameView(const FrameNeeds&)> host;
};

/// The squared distance within which a live agent is of interest to the action camera: (2 r_p)^2,
/// r_p = 10 m when the frame gives none.
double interest_near2(double r_p);

/// The summary of the frame's agents (kernels/fleet_summary.hpp): blocks of kSummaryBlock agents
/// in id order, joined in block order, as the GPU backend computes it.
kernels::SummaryPart summarize(const FrameView& f);

}  // namespace shoal::sim
