#pragma once
// Non-owning views of caller-owned pixel buffers. Interleaved channels; stride in elements.
#include <cstddef>
#include <cstdint>

namespace dub4 {

template <typename T>
struct ImageView {
  T* data = nullptr;
  int width = 0;
  int height = 0;
  int channels = 1;
  std::ptrdiff_t stride = 0;  // elements between the starts of consecutive rows

  T* row(int y) const { return data + y * stride; }
  T& at(int x, int y, int c = 0) const { return data[y * stride + x * channels + c]; }
  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  std::size_t pixel_count() const { return std::size_t(width) * std::size_t(height); }
};

using ImageU8 = ImageView<std::uint8_t>;
using ConstImageU8 = ImageView<const std::uint8_t>;
using ImageF32 = ImageView<float>;
using ConstImageF32 = ImageView<const float>;

template <typename T>
ImageView<const T> as_const(const ImageView<T>& v) {
  return {v.data, v.width, v.height, v.channels, v.stride};
}

template <typename T>
ImageView<T> make_view(T* data, int width, int height, int channels = 1) {
  return {data, width, height, channels, std::ptrdiff_t(width) * channels};
}

}  // namespace dub4
