// Owning, move-only, backend-tagged arrays (the only owners of batch memory) and the non-owning
// views that kernels see. Allocations are counted by host/memory.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "host/backend.h"

namespace aerobatch {

namespace detail {
void* backend_alloc(Backend b, size_t bytes);  // throws a clear error with the size on failure
void backend_free(Backend b, void* p, size_t bytes) noexcept;
void backend_copy(Backend dst_b, void* dst, Backend src_b, const void* src, size_t bytes);
void backend_fill_bytes(Backend b, void* p, unsigned char value, size_t bytes);
void backend_synchronize(Backend b);
}  // namespace detail

// A non-owning view: pointer and element count. Trivially copyable, so it goes into kernels.
template <class T>
struct Span {
  T* data = nullptr;
  int64_t size = 0;
};

template <class T>
class Buffer {
 public:
  Buffer() = default;
  Buffer(Backend backend, int64_t size) : backend_(backend), size_(size) {
    if (size_ > 0) data_ = static_cast<T*>(detail::backend_alloc(backend_, bytes()));
  }
  ~Buffer() { reset(); }
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  Buffer(Buffer&& o) noexcept : backend_(o.backend_), data_(o.data_), size_(o.size_) {
    o.data_ = nullptr;
    o.size_ = 0;
  }
  Buffer& operator=(Buffer&& o) noexcept {
    if (this != &o) {
      reset();
      backend_ = o.backend_;
      data_ = o.data_;
      size_ = o.size_;
      o.data_ = nullptr;
      o.size_ = 0;
    }
    return *this;
  }

  void reset() noexcept {
    if (data_) detail::backend_free(backend_, data_, bytes());
    data_ = nullptr;
    size_ = 0;
  }

  Backend backend() const { return backend_; }
  T* data() { return data_; }
  const T* data() const { return data_; }
  int64_t size() const { return size_; }
  size_t bytes() const { return size_t(size_) * sizeof(T); }
  Span<T> span() { return {data_, size_}; }
  Span<const T> span() const { return {data_, size_}; }

  // Fills every byte with `value`: 0xFF poisons floats with NaN so unwritten outputs show up.
  void fill_bytes(unsigned char value) {
    detail::backend_fill_bytes(backend_, data_, value, bytes());
  }

  void copy_from_host(const T* src, int64_t count) {
    detail::backend_copy(backend_, data_, Backend::kCpu, src, size_t(count) * sizeof(T));
  }
  void copy_from(const Buffer& src) {
    detail::backend_copy(backend_, data_, src.backend_, src.data_, src.bytes());
  }
  std::vector<T> to_host() const {
    std::vector<T> out(static_cast<size_t>(size_));
    if (size_ > 0) detail::backend_copy(Backend::kCpu, out.data(), backend_, data_, bytes());
    return out;
  }

 private:
  Backend backend_ = Backend::kCpu;
  T* data_ = nullptr;
  int64_t size_ = 0;
};

template <class T>
Buffer<T> buffer_from_host(Backend b, const std::vector<T>& v) {
  Buffer<T> buf(b, int64_t(v.size()));
  if (!v.empty()) buf.copy_from_host(v.data(), int64_t(v.size()));
  return buf;
}

}  // namespace aerobatch
