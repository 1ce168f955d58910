// The binding's arrays: storage left uninitialised and, when large, placed in
// transparent huge pages (see adviseHugePages in deformer_buffer.cpp).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

namespace bulgekit::detail {

inline constexpr std::size_t kHugePage = std::size_t{2} << 20;
inline constexpr std::size_t kCacheLine = 64;

// Asks Linux to back the whole huge pages inside [data, data + bytes) with
// transparent huge pages; only advice, and nothing elsewhere.
void adviseHugePages(void* data, std::size_t bytes);

// `vector` holding `size` copies of `value`, its storage advised as above.
template <class T>
void assignLarge(std::vector<T>& vector, std::size_t size, T value) {
  if (vector.capacity() < size) {
    std::vector<T> fresh;
    fresh.reserve(size);  // allocates without touching the pages
    adviseHugePages(fresh.data(), size * sizeof(T));
    vector.swap(fresh);
  }
  vector.assign(size, value);
}

// An array of a binding's, left uninitialised (binding writes every element
// before anything reads it, and threads share the first touch), in huge pages
// when it is large. Move-only.
template <class T>
class Buffer {
 public:
  Buffer() = default;
  explicit Buffer(std::size_t size) : size_(size) {
    const std::size_t bytes = std::max<std::size_t>(size * sizeof(T), 1);
    void* block = nullptr;
    if (bytes >= 2 * kHugePage) {
      block = std::aligned_alloc(kHugePage, (bytes + kHugePage - 1) / kHugePage * kHugePage);
      if (block != nullptr) adviseHugePages(block, bytes);
    }
    // Whole cache lines at least, so that a block of the blocked arrays
    // (deformer_internal.h) is whole lines for its loads and prefetches.
    if (block == nullptr)
      block = std::aligned_alloc(kCacheLine, (bytes + kCacheLine - 1) / kCacheLine * kCacheLine);
    if (block == nullptr) throw std::bad_alloc();  // as a std::vector would
    data_ = static_cast<T*>(block);
  }
  ~Buffer() { std::free(data_); }
  Buffer(Buffer&& other) noexcept
      : data_(std::exchange(other.data_, nullptr)), size_(std::exchange(other.size_, 0)) {}
  Buffer& operator=(Buffer&& other) noexcept {
    std::swap(data_, other.data_);
    std::swap(size_, other.size_);
    return *this;
  }

  [[nodiscard]] T* data() { return data_; }
  [[nodiscard]] const T* data() const { return data_; }
  [[nodiscard]] std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace bulgekit::detail
