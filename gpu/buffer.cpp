#include "gpu/buffer.hpp"

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gpu/gl.hpp"
#include "gpu/gpu_error.hpp"

namespace shoal::gpu {

namespace {

void check(const char* step, std::size_t bytes) {
  const GLenum e = glGetError();
  if (e == GL_OUT_OF_MEMORY)
    throw GpuError(std::string("gpu: ") + step + " of " + std::to_string(bytes) + " bytes failed (GL_OUT_OF_MEMORY)");
  if (e != GL_NO_ERROR) throw GpuError(std::string("gpu: ") + step + " failed (GL error " + std::to_string(e) + ")");
}

}  // namespace

ColumnBuffer::ColumnBuffer(std::size_t columns, std::size_t stride, std::size_t elem_bytes) {
  reshape(columns, stride, elem_bytes);
}

ColumnBuffer::~ColumnBuffer() {
  if (id_ != 0) glDeleteBuffers(1, &id_);
}

ColumnBuffer::ColumnBuffer(ColumnBuffer&& o) noexcept
    : id_(std::exchange(o.id_, 0)), columns_(o.columns_), stride_(o.stride_), elem_(o.elem_) {}

ColumnBuffer& ColumnBuffer::operator=(ColumnBuffer&& o) noexcept {
  if (this != &o) {
    if (id_ != 0) glDeleteBuffers(1, &id_);
    id_ = std::exchange(o.id_, 0);
    columns_ = o.columns_, stride_ = o.stride_, elem_ = o.elem_;
  }
  return *this;
}

void ColumnBuffer::reshape(std::size_t columns, std::size_t stride, std::size_t elem_bytes) {
  if (id_ != 0 && columns == columns_ && stride == stride_ && elem_bytes == elem_) return;
  if (id_ == 0) glGenBuffers(1, &id_);
  columns_ = columns, stride_ = stride, elem_ = elem_bytes;
  const std::size_t bytes = columns * stride * elem_bytes;
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, id_);
  glBufferData(GL_SHADER_STORAGE_BUFFER, static_cast<GLsizeiptr>(bytes > 0 ? bytes : elem_bytes), nullptr,
               GL_DYNAMIC_COPY);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  check("glBufferData", bytes);
}

void ColumnBuffer::upload_raw(std::size_t c, const void* data, std::size_t bytes) {
  if (c >= columns_ || bytes > stride_ * elem_) throw GpuError("gpu: upload past the end of a column buffer");
  if (bytes == 0) return;
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, id_);
  glBufferSubData(GL_SHADER_STORAGE_BUFFER, static_cast<GLintptr>(c * stride_ * elem_), static_cast<GLsizeiptr>(bytes),
                  data);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  check("glBufferSubData", bytes);
}

void ColumnBuffer::download_raw(std::size_t c, void* data, std::size_t bytes, std::size_t offset) const {
  if (c >= columns_ || offset + bytes > stride_ * elem_)
    throw GpuError("gpu: download past the end of a column buffer");
  if (bytes == 0) return;
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, id_);
  glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, static_cast<GLintptr>(c * stride_ * elem_ + offset),
                     static_cast<GLsizeiptr>(bytes), data);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  check("glGetBufferSubData", bytes);
}

void ColumnBuffer::upload(std::size_t c, std::span<const double> v) { upload_raw(c, v.data(), v.size_bytes()); }
void ColumnBuffer::upload(std::size_t c, std::span<const std::int32_t> v) { upload_raw(c, v.data(), v.size_bytes()); }
void ColumnBuffer::upload(std::size_t c, std::span<const std::uint32_t> v) { upload_raw(c, v.data(), v.size_bytes()); }
void ColumnBuffer::download(std::size_t c, std::span<double> v) const { download_raw(c, v.data(), v.size_bytes()); }
void ColumnBuffer::download(std::size_t c, std::span<std::int32_t> v) const {
  download_raw(c, v.data(), v.size_bytes());
}
void ColumnBuffer::download(std::size_t c, std::span<std::uint32_t> v) const {
  download_raw(c, v.data(), v.size_bytes());
}

void ColumnBuffer::download(std::size_t c, std::size_t first, std::span<double> v) const {
  download_raw(c, v.data(), v.size_bytes(), first * sizeof(double));
}

void ColumnBuffer::download(std::size_t c, std::size_t first, std::span<std::uint32_t> v) const {
  download_raw(c, v.data(), v.size_bytes(), first * sizeof(std::uint32_t));
}

void ColumnBuffer::copy_column(std::size_t c, ColumnBuffer& dst, std::size_t dst_c) const {
  if (c >= columns_ || dst_c >= dst.columns_ || elem_ != dst.elem_ || stride_ != dst.stride_)
    throw GpuError("gpu: column copy between buffers of different shapes");
  const std::size_t bytes = stride_ * elem_;
  if (bytes == 0) return;
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  glBindBuffer(GL_COPY_READ_BUFFER, id_);
  glBindBuffer(GL_COPY_WRITE_BUFFER, dst.id_);
  glCopyBufferSubData(GL_COPY_READ_BUFFER, GL_COPY_WRITE_BUFFER, static_cast<GLintptr>(c * bytes),
                      static_cast<GLintptr>(dst_c * bytes), static_cast<GLsizeiptr>(bytes));
  glBindBuffer(GL_COPY_READ_BUFFER, 0);
  glBindBuffer(GL_COPY_WRITE_BUFFER, 0);
  check("glCopyBufferSubData", bytes);
}

void ColumnBuffer::copy_to(std::size_t c, unsigned dst, std::size_t dst_offset, std::size_t bytes) const {
  if (c >= columns_ || bytes > stride_ * elem_) throw GpuError("gpu: copy past the end of a column buffer");
  if (bytes == 0) return;
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  glBindBuffer(GL_COPY_READ_BUFFER, id_);
  glBindBuffer(GL_COPY_WRITE_BUFFER, dst);
  glCopyBufferSubData(GL_COPY_READ_BUFFER, GL_COPY_WRITE_BUFFER, static_cast<GLintptr>(c * stride_ * elem_),
                      static_cast<GLintptr>(dst_offset), static_cast<GLsizeiptr>(bytes));
  glBindBuffer(GL_COPY_READ_BUFFER, 0);
  glBindBuffer(GL_COPY_WRITE_BUFFER, 0);
  check("glCopyBufferSubData", bytes);
}

void ColumnBuffer::upload_bytes(std::size_t c, std::span<const std::uint8_t> v) {
  std::vector<std::uint32_t> words((v.size() + 3) / 4, 0u);
  for (std::size_t i = 0; i < v.size(); ++i) words[i / 4] |= static_cast<std::uint32_t>(v[i]) << (8 * (i % 4));
  upload(c, std::span<const std::uint32_t>(words));
}

void ColumnBuffer::download_bytes(std::size_t c, std::span<std::uint8_t> out) const {
  std::vector<std::uint32_t> words((out.size() + 3) / 4, 0u);
  download(c, std::span<std::uint32_t>(words));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<std::uint8_t>(words[i / 4] >> (8 * (i % 4)));
}

void ColumnBuffer::fill32(std::size_t c, std::uint32_t pattern) {
  if (c >= columns_ || elem_ != 4) throw GpuError("gpu: fill32 needs a 4-byte column buffer");
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, id_);
  glClearBufferSubData(GL_SHADER_STORAGE_BUFFER, GL_R32UI, static_cast<GLintptr>(c * stride_ * 4),
                       static_cast<GLsizeiptr>(stride_ * 4), GL_RED_INTEGER, GL_UNSIGNED_INT, &pattern);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  check("glClearBufferSubData", stride_ * 4);
}

void ColumnBuffer::bind(unsigned binding) const { glBindBufferBase(GL_SHADER_STORAGE_BUFFER, binding, id_); }

bool ReadbackBuffer::supported() {
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major > 4 || (major == 4 && minor >= 4)) return true;
  GLint count = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &count);
  for (GLint i = 0; i < count; ++i)
    if (std::string_view(reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)))) ==
        "GL_ARB_buffer_storage")
      return true;
  return false;
}

ReadbackBuffer::ReadbackBuffer(std::size_t bytes) : bytes_(bytes) {
  constexpr GLbitfield kMap = GL_MAP_READ_BIT | GL_MAP_PERSISTENT_BIT | GL_MAP_COHERENT_BIT;
  glGenBuffers(1, &id_);
  glBindBuffer(GL_COPY_WRITE_BUFFER, id_);
  glBufferStorage(GL_COPY_WRITE_BUFFER, static_cast<GLsizeiptr>(bytes > 0 ? bytes : 4), nullptr,
                  kMap | GL_CLIENT_STORAGE_BIT);
  check("glBufferStorage", bytes);
  data_ = static_cast<const std::uint8_t*>(
      glMapBufferRange(GL_COPY_WRITE_BUFFER, 0, static_cast<GLsizeiptr>(bytes > 0 ? bytes : 4), kMap));
  glBindBuffer(GL_COPY_WRITE_BUFFER, 0);
  if (data_ == nullptr) {
    glDeleteBuffers(1, &id_);
    throw GpuError("gpu: mapping a readback buffer of " + std::to_string(bytes) + " bytes failed");
  }
}

ReadbackBuffer::~ReadbackBuffer() {
  if (sync_ != nullptr) glDeleteSync(static_cast<GLsync>(sync_));
  glBindBuffer(GL_COPY_WRITE_BUFFER, id_);
  glUnmapBuffer(GL_COPY_WRITE_BUFFER);
  glBindBuffer(GL_COPY_WRITE_BUFFER, 0);
  glDeleteBuffers(1, &id_);
}

void ReadbackBuffer::fence() {
  if (sync_ != nullptr) glDeleteSync(static_cast<GLsync>(sync_));
  glMemoryBarrier(GL_CLIENT_MAPPED_BUFFER_BARRIER_BIT);
  sync_ = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  glFlush();  // the fence reaches the device, so a wait on it ends
  if (sync_ == nullptr) throw GpuError("gpu: glFenceSync failed");
}

bool ReadbackBuffer::poll(bool block) {
  if (sync_ == nullptr) return true;
  constexpr GLuint64 kSecond = 1000000000;
  for (;;) {
    const GLenum r = glClientWaitSync(static_cast<GLsync>(sync_), 0, block ? kSecond : 0);
    if (r == GL_WAIT_FAILED) throw GpuError("gpu: waiting for a readback failed (glClientWaitSync)");
    if (r == GL_ALREADY_SIGNALED || r == GL_CONDITION_SATISFIED) break;
    if (!block) return false;  // GL_TIMEOUT_EXPIRED: still in flight
  }
  glDeleteSync(static_cast<GLsync>(sync_));
  sync_ = nullptr;
  return true;
}

}  // namespace shoal::gpu
