#pragma once
// A scene: every parameter of a run, loaded from TOML (scenes/) and checked against one schema
// (scene_schema.cpp) that also drives --set, run.json and docs/scene-reference.md.
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "kernels/control.hpp"
#include "kernels/diffusion.hpp"

namespace shoal::sim {

// Scene choices, bound to enums when the scene is loaded (the schema maps each to its TOML
// spelling, in declaration order), so no string is compared after load.

/// scene.integrator: how a control substep advances the plant.
enum class Integrator : std::uint8_t { kZoh = 0, kRk4 = 1 };
/// scene.backend: where the step runs (gpu: the compute shaders of gpu/, bitwise the CPU's).
enum class BackendKind : std::uint8_t { kCpu = 0, kGpu = 1 };
/// output.format: agents.csv or agents.h5.
enum class OutputFormat : std::uint8_t { kCsv = 0, kHdf5 = 1 };
/// fleet.layout: a jittered lattice of fleet.count agents, or the [[agents]] list.
enum class Layout : std::uint8_t { kLattice = 0, kList = 1 };
/// predator.target_estimate: the predator chases its ATC estimate w^n (4.34) or the true position.
enum class PredatorAim : std::uint8_t { kAtc = 0, kTruth = 1 };
/// evasion.heading: the evasion heading re-planned every navigation step, or fixed at entry.
enum class EvasionHeading : std::uint8_t { kReplan = 0, kFixed = 1 };
/// evasion.side_from: the escape side from the predator's orientation (Assumption 4) or v^p (4.33).
enum class EvasionSide : std::uint8_t { kTruth = 0, kEstimate = 1 };
/// video.color_by: what an agent's colour shows.
enum class ColorBy : std::uint8_t {
  kMode = 0,
  kSpeed = 1,
  kTrackingError = 2,
  kHeading = 3,
  kFoodEstimateError = 4,      ///< |w^f_k - food|, m
  kPredatorEstimateError = 5,  ///< |w^p_k - predator|, m
};
/// video.camera: fixed bounds, fit the fleet, follow its centroid, or follow the action (the
/// predator and the agents near it, smoothed over time).
enum class CameraMode : std::uint8_t { kFixed = 0, kFit = 1, kFollow = 2, kAction = 3 };
/// video.draw: agents as darts/points, a density field of the fleet, or the one that fits the zoom.
enum class DrawMode : std::uint8_t { kAuto = 0, kPoints = 1, kDensity = 2 };

/// A scene problem: the message names the file, the line (where there is one) and the key.
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One agent given explicitly ([[agents]]): start pose and the reference it starts from.
struct AgentInit {
  double x = 0, y = 0;          ///< start position, m
  double theta_deg = 0;         ///< start heading, degrees
  double ref_x = 0, ref_y = 0;  ///< reference start (x_d, y_d), m
  double ref_theta_deg = 0;     ///< reference heading theta_d, degrees
  double ref_v = 0;             ///< reference speed v_d, m/s
  double ref_w = 0;             ///< reference turn rate w_d, rad/s
};

/// All parameters of a run. Units are stated in scene_schema.cpp beside every key.
struct SceneParams {
  struct Scene {
    std::string name = "unnamed";
    std::string description;
    std::int64_t seed = 1;
    double duration = 10.0;      // s
    double dt = 0.3;             // navigation step, s (Table 6.1)
    std::int64_t substeps = 30;  // control substeps per navigation step
    Integrator integrator = Integrator::kZoh;
    BackendKind backend = BackendKind::kCpu;
  } scene;
  struct Output {
    std::int64_t every = 30;                   // control substeps between agents.csv rows
    bool agents = true;                        // write agents.csv
    std::int64_t agents_max = 100000;          // refuse agents.csv for more agents than this (format csv)
    OutputFormat format = OutputFormat::kCsv;  // agents.csv or agents.h5
    std::int64_t deflate =
        0;  // HDF5 deflate level, 0 = none (fastest; 1 shrinks agents.h5 ~1.6x at ~2x the write time)
    bool plots = true;
    bool estimates = false;  // also store the food and predator estimates w^f, w^p (wf_x, wf_y, wp_x, wp_y)
  } output;
  struct Fleet {
    Layout layout = Layout::kLattice;
    std::int64_t count = 49;
    double spacing = 4.0;                   // m
    double origin_x = 0.0, origin_y = 0.0;  // m, lattice's first corner
    double jitter = 0.1;                    // m
    double heading_deg = 45.0;              // deg
  } fleet;
  std::vector<AgentInit> agents;  ///< [[agents]] when fleet.layout = "list"
  struct Navigation {
    bool enabled = true;
    std::int64_t n_max = 6;
    double range = 6.0;    // R, m
    double spacing = 4.0;  // r, m
    double r_p = 12.0;     // m
    double mu = 1.0;
    double mu_v = 0.5;
    double alpha = 1.0, beta = 2.0, lambda = 0.5, gamma = 3.0;
    double v_max = 1.0;            // m/s
    double reunion_range = 6.0;    // m, = R
    double food_softening = 20.0;  // m
    kernels::Weights weights = kernels::Weights::kUniform;
  } navigation;
  struct Sensing {
    double noise_u = 0.01;  // std dev of each component of the direction noise
    double noise_d = 0.05;  // std dev of the distance noise, m
  } sensing;
  struct Food {
    double x = 118.0, y = 118.0;  // m
    double reach_radius = 20.0;   // m
  } food;
  struct Predator {
    bool enabled = false;
    double x = 50.0, y = 50.0;  // m
    double theta_deg = -135.0;
    double speed_factor = 1.5;    // c of (4.34)
    double capture_radius = 1.0;  // m
    bool remove_captured = false;
    PredatorAim target_estimate = PredatorAim::kAtc;  // w^n of (4.34)
  } predator;
  struct Evasion {
    double theta_c_deg = 90.0;
    double speed = 1.0;  // v_e, m/s
    double gamma2 = 0.8;
    EvasionHeading heading = EvasionHeading::kReplan;
    EvasionSide side_from = EvasionSide::kTruth;
    double exit_margin = 6.0;  // m: leave evasion at d_p >= r_p + this
  } evasion;
  struct Control {
    kernels::ControlLaw law = kernels::ControlLaw::kBackstepping;
    double k1 = 1.0, k2 = 20.0, k3 = 90.0;
    double k4 = 0.5, k5 = 75.0, k6 = 20.0;
    double a1 = 2.0, a2 = 1.0, a3 = 2.0, a4 = 1.0;
    kernels::FlVariant fl_variant = kernels::FlVariant::kWithReferenceVelocity;
    double fl_min_speed = 1e-3;  // m/s
    bool limits = false;
    double u1_max = 2.0, u2_max = 10.0, du1_max = 5.0, du2_max = 100.0;
  } control;
  struct Metrics {
    double safety_distance = 1.0;  // m
    std::int64_t every = 1;        // navigation steps between metrics rows (and the last step)
    double epsilon = 0.4;          // m, epsilon of (4.16)/(5.28)
  } metrics;
  struct Video {
    std::int64_t width = 1280, height = 720;
    std::int64_t fps = 30;
    std::int64_t frames_per_step = 1;
    CameraMode camera = CameraMode::kFit;
    double xmin = -20, xmax = 140, ymin = -20, ymax = 140;  // m, for camera = "fixed"
    bool trails = true;
    std::int64_t trail_length = 40;  // frames
    bool links = false;
    std::int64_t msaa = 4;
    ColorBy color_by = ColorBy::kMode;
    DrawMode draw = DrawMode::kAuto;
    double action_height = 0;  // m, least height of the action camera's view (0 = 4 r_p)
  } video;
};

/// Navigation steps in a run of these parameters: duration / dt, rounded to the nearest integer.
/// The one definition (Scene::steps, the step clock and the estimates all use it).
std::int64_t navigation_steps(const SceneParams& p);
/// Agents in the fleet: the [[agents]] tables of a list, else fleet.count.
std::int64_t agent_count(const SceneParams& p);
/// Control substep h = dt / substeps, s: the one definition.
inline double control_substep(const SceneParams& p) { return p.scene.dt / static_cast<double>(p.scene.substeps); }

/// Where each key was given: "file:line" for a key of the scene file, "--set key=value" for an
/// override ("agents" for the [[agents]] array).
using KeyLocations = std::map<std::string, std::string>;

/// A loaded, validated scene.
struct Scene {
  std::filesystem::path path;          ///< file it came from ("" when built in code)
  std::string sha256;                  ///< SHA-256 of the file's bytes, hex
  std::string text;                    ///< the scene file's bytes (kept for checkpoints)
  std::string origin;                  ///< the name used in messages (the path as given)
  std::vector<std::string> overrides;  ///< the --set values applied, in order
  KeyLocations where;                  ///< where each key was given, for checks made after loading
  SceneParams params;

  /// Navigation steps in the run (navigation_steps).
  std::int64_t steps() const { return navigation_steps(params); }
  /// Number of agents.
  std::int64_t agent_count() const { return shoal::sim::agent_count(params); }
  /// Control substep h = dt / substeps, s (control_substep).
  double h() const { return control_substep(params); }
};

/// Loads and validates a scene file, then applies the overrides ("key=value", same checks).
/// Throws SceneError with one line naming the file, line and key.
Scene load_scene(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});

/// Parses and validates scene text; `origin` names it in messages. Used by load_scene and the fuzzer.
Scene parse_scene(std::string_view text, const std::string& origin, const std::vector<std::string>& overrides = {});

/// Cross-key checks (ranges that depend on other keys); throws SceneError naming `origin`. Whether
/// the fleet fits this machine's memory, and agents.csv its row limit, is checked after loading
/// (sim::check_sizes, sim/memory_estimate.hpp): the scene layer cannot size the state.
void check_scene(const SceneParams& p, const std::string& origin);

/// The same, citing the line (or --set value) of the first involved key found in `where`.
void check_scene(const SceneParams& p, const std::string& origin, const KeyLocations& where);

/// "file:line: " (or "--set key=value: ") of the first of `keys` found in `where`, else "origin: ":
/// how a refusal that involves several keys names the place to change.
std::string key_location(const KeyLocations& where, const std::string& origin,
                         std::initializer_list<std::string_view> keys);

}  // namespace shoal::sim
