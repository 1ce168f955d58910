#include "png_decode.h"

#include <cairo/cairo.h>

#include <algorithm>
#include <cstring>

namespace bulgekit::testing {

namespace {

struct PngStream {
  const std::vector<std::uint8_t>* bytes;
  std::size_t offset = 0;
};

cairo_status_t readPng(void* closure, unsigned char* data, unsigned int length) {
  auto* stream = static_cast<PngStream*>(closure);
  if (stream->offset + length > stream->bytes->size()) return CAIRO_STATUS_READ_ERROR;
  std::memcpy(data, stream->bytes->data() + stream->offset, length);
  stream->offset += length;
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

DecodedPng decodePng(const std::vector<std::uint8_t>& bytes) {
  PngStream stream{&bytes};
  cairo_surface_t* surface = cairo_image_surface_create_from_png_stream(readPng, &stream);
  DecodedPng out;
  if (cairo_surface_status(surface) == CAIRO_STATUS_SUCCESS) {
    out.width = cairo_image_surface_get_width(surface);
    out.height = cairo_image_surface_get_height(surface);
    const int stride = cairo_image_surface_get_stride(surface);
    const unsigned char* data = cairo_image_surface_get_data(surface);
    out.rgba.resize(static_cast<std::size_t>(out.width) * out.height * 4);
    for (int y = 0; y < out.height; ++y) {
      const auto* row = reinterpret_cast<const std::uint32_t*>(data + y * stride);
      for (int x = 0; x < out.width; ++x) {
        // cairo holds premultiplied ARGB in native-endian words.
        const std::uint32_t argb = row[x];
        const std::uint32_t a = argb >> 24;
        auto straight = [a](std::uint32_t c) {
          return static_cast<std::uint8_t>(
              a == 0 ? 0 : std::min<std::uint32_t>(255, (c * 255 + a / 2) / a));
        };
        std::uint8_t* p = &out.rgba[(static_cast<std::size_t>(y) * out.width + x) * 4];
        p[0] = straight((argb >> 16) & 0xFF);
        p[1] = straight((argb >> 8) & 0xFF);
        p[2] = straight(argb & 0xFF);
        p[3] = static_cast<std::uint8_t>(a);
      }
    }
  }
  cairo_surface_destroy(surface);
  return out;
}

}  // namespace bulgekit::testing
