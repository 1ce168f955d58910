// Private to the picture layer's renderer (src/render*.cpp): the cairo
// surface helpers that renderPicture and renderCompare share.
#pragma once

#include <cairo.h>

#include <memory>
#include <string>

#include "bulgekit/render.h"

namespace bulgekit {

using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using CairoPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

// A cairo surface holding `image`; check its status before drawing with it.
SurfacePtr surfaceFromImage(const Image& image);

// The surface as PNG bytes, or cairo's error.
PngResult writePng(cairo_surface_t* surface);

// The backdrop of every shaded picture: a soft studio gradient, light at the top.
void paintBackdrop(cairo_t* cr, double width, double height);

// The title in bold and the subtitle under it, each shortened to `max_width`.
void drawHeading(cairo_t* cr, const std::string& title, const std::string& subtitle, double x,
                 double y, double size, double max_width);

// Empty when `size` is a picture size renderPicture and renderCompare accept,
// else the error.
std::string checkSize(int size);

}  // namespace bulgekit
