#include "render/egl_context.hpp"

#include "gpu/gpu_error.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

EglContext::EglContext() {
  try {
    gl_ = gpu::shared_context(gpu::ContextNeeds::kDraw);
  } catch (const gpu::GpuError& e) {
    throw RenderError(e.what());
  }
}

// The renderer's GL objects are deleted before this runs (they are members after context_); the
// context itself goes with its last holder.
EglContext::~EglContext() = default;

void EglContext::make_current() {
  try {
    gl_->make_current();
  } catch (const gpu::GpuError& e) {
    throw RenderError(e.what());
  }
}

}  // namespace shoal::render
