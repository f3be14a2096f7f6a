#pragma once
// The GL limits a run of the GPU backend depends on, checked against the scene before the run
// touches its folder: every storage buffer against GL_MAX_SHADER_STORAGE_BLOCK_SIZE (GL promises
// only 2^27 bytes), every buffer's element count against 2^31 (GLSL's .length() and the drivers'
// offsets are int) and the neighbour rows' n * n_max index against 2^32 (the kernels index with
// uint), and the most storage blocks one program binds against GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::gpu {

struct ComputeLimits;

/// Test hooks replacing GL_MAX_SHADER_STORAGE_BLOCK_SIZE (bytes) and
/// GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS, so the refusals can be triggered on any machine
/// (tests/test_gpu_limits.cpp). Not for users.
inline constexpr const char* kFakeMaxSsboBytesEnv = "SHOAL_GPU_MAX_SSBO_BYTES";
inline constexpr const char* kFakeMaxSsboBlocksEnv = "SHOAL_GPU_MAX_SSBO_BLOCKS";

/// One storage buffer the backend allocates: what it holds, its bytes and its elements.
struct BufferNeed {
  std::string name;            ///< e.g. "plant columns (zoh)"
  std::uint64_t bytes = 0;     ///< columns x stride x element size
  std::uint64_t elements = 0;  ///< columns x stride
};

/// The storage buffers a GPU run of scene p allocates whose size grows with the fleet, shaped as
/// the backend's reshape calls shape them (gpu/zoh_substeps.cpp, grid.cpp, diffusion.cpp,
/// navigation.cpp, gpu_backend.cpp; tests/test_gpu_limits.cpp compares the two). Pure arithmetic:
/// no context needed.
std::vector<BufferNeed> device_buffers(const sim::SceneParams& p);

/// The most shader storage blocks one of the backend's programs declares (counted in the embedded
/// sources, includes expanded; a block behind an #if counts too, so this errs high): of every
/// program with navigation, else of the substep, frame, guard, summary and density programs.
int max_storage_blocks_bound(bool navigation);

/// The limits after the test hooks.
ComputeLimits effective_limits(const ComputeLimits& device);

/// Why scene p cannot run within `limits` on `renderer` (one line), or nullopt.
std::optional<std::string> limits_refusal(const sim::SceneParams& p, const ComputeLimits& limits,
                                          const std::string& renderer);

}  // namespace shoal::gpu
