#pragma once
// Device memory for the compute kernels: a shader storage buffer holding `columns` structure-of-
// arrays columns of one element type, each `stride` elements long (n rounded up to kColumnAlign),
// so one binding carries several columns and a shader addresses column c of item i as
// data[c * stride + i]. Byte columns (modes, flags) are packed four to a 32-bit word.
#include <cstddef>
#include <cstdint>
#include <span>

namespace shoal::gpu {

/// Columns are padded to a multiple of this many elements (keeps every column 256-byte aligned).
inline constexpr std::size_t kColumnAlign = 64;

/// Elements per column for n items.
constexpr std::size_t column_stride(std::size_t n) { return (n + kColumnAlign - 1) / kColumnAlign * kColumnAlign; }

/// A GL buffer of `columns` columns of `elem_bytes`-byte elements, `stride` elements each. Owns
/// the GL buffer object; movable, not copyable. Needs a current GlContext.
class ColumnBuffer {
 public:
  ColumnBuffer() = default;
  /// Allocates columns x stride elements of elem_bytes (contents undefined until uploaded).
  ColumnBuffer(std::size_t columns, std::size_t stride, std::size_t elem_bytes);
  ~ColumnBuffer();
  ColumnBuffer(ColumnBuffer&& o) noexcept;
  ColumnBuffer& operator=(ColumnBuffer&& o) noexcept;
  ColumnBuffer(const ColumnBuffer&) = delete;
  ColumnBuffer& operator=(const ColumnBuffer&) = delete;

  /// Resizes (reallocating only when the shape changes).
  void reshape(std::size_t columns, std::size_t stride, std::size_t elem_bytes);
  /// Copies host values into column c (values.size() <= stride).
  void upload(std::size_t c, std::span<const double> values);
  void upload(std::size_t c, std::span<const std::int32_t> values);
  void upload(std::size_t c, std::span<const std::uint32_t> values);
  /// Packs bytes four to a word into column c of a 4-byte buffer (stride counts words).
  void upload_bytes(std::size_t c, std::span<const std::uint8_t> values);
  /// Fills column c with one 32-bit pattern (e.g. 0, or 0xffffffff for -1 ids).
  void fill32(std::size_t c, std::uint32_t pattern);
  /// Copies column c back to the host (waits for the kernels that wrote it).
  void download(std::size_t c, std::span<double> out) const;
  void download(std::size_t c, std::span<std::int32_t> out) const;
  void download(std::size_t c, std::span<std::uint32_t> out) const;
  /// Copies elements [first, first + out.size()) of column c back (one value, say).
  void download(std::size_t c, std::size_t first, std::span<double> out) const;
  void download(std::size_t c, std::size_t first, std::span<std::uint32_t> out) const;
  /// Copies column c into column dst_c of dst on the device, no readback (same element size and
  /// stride). Ordered after the kernels that wrote it and before those that read dst.
  void copy_column(std::size_t c, ColumnBuffer& dst, std::size_t dst_c) const;
  /// Copies the first `bytes` of column c into GL buffer `dst` at byte `dst_offset`, on the device
  /// (ordered after the kernels that wrote it).
  void copy_to(std::size_t c, unsigned dst, std::size_t dst_offset, std::size_t bytes) const;
  /// Unpacks bytes of column c of a 4-byte buffer.
  void download_bytes(std::size_t c, std::span<std::uint8_t> out) const;
  /// Binds the whole buffer to shader storage binding point `binding`.
  void bind(unsigned binding) const;
  /// Elements per column.
  std::size_t stride() const { return stride_; }
  /// Bytes of device memory held.
  std::size_t bytes() const { return columns_ * stride_ * elem_; }
  /// The GL buffer object.
  unsigned id() const { return id_; }

 private:
  void upload_raw(std::size_t c, const void* data, std::size_t bytes);
  void download_raw(std::size_t c, void* data, std::size_t bytes, std::size_t offset = 0) const;
  unsigned id_ = 0;
  std::size_t columns_ = 0, stride_ = 0, elem_ = 0;
};

/// Host memory the device copies into while the host goes on: a GL buffer in client memory,
/// mapped for reading once and for good (GL 4.4 buffer storage, persistent and coherent). Queue
/// the copies (ColumnBuffer::copy_to into id()), then fence(); once poll() says they have landed,
/// data() holds them. Needs a current GlContext for everything but data(); movable, not copyable.
class ReadbackBuffer {
 public:
  /// Whether the current context has buffer storage (GL 4.4, or GL_ARB_buffer_storage).
  static bool supported();
  explicit ReadbackBuffer(std::size_t bytes);
  ~ReadbackBuffer();
  ReadbackBuffer(const ReadbackBuffer&) = delete;
  ReadbackBuffer& operator=(const ReadbackBuffer&) = delete;

  /// Marks the end of the copies queued so far.
  void fence();
  /// True once the copies before the last fence() have landed (none pending: true); with
  /// `block`, waits for them. Throws GpuError when the wait fails.
  bool poll(bool block);
  unsigned id() const { return id_; }
  std::size_t size() const { return bytes_; }
  const std::uint8_t* data() const { return data_; }

 private:
  unsigned id_ = 0;
  std::size_t bytes_ = 0;
  const std::uint8_t* data_ = nullptr;
  void* sync_ = nullptr;  // GLsync of the last fence(), until it has signalled
};

}  // namespace shoal::gpu
