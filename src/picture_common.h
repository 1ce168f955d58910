// Helpers shared by the two picture makers (plot.cpp and render.cpp): cairo
// text, tick values and labels, writing a surface to PNG bytes. Private to the
// library.
#pragma once

#include <cairo.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace bulgekit::picture {

// fonts-dejavu-core is installed by the project's setup; cairo falls back to
// another sans face when it is missing, so pictures still come out.
inline constexpr const char* kFont = "DejaVu Sans";

enum class Weight { kNormal, kBold };

inline void setFont(cairo_t* cr, double size, Weight weight = Weight::kNormal) {
  cairo_select_font_face(
      cr, kFont, CAIRO_FONT_SLANT_NORMAL,
      weight == Weight::kBold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

inline double textWidth(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  return extents.x_advance;
}

// Shortens `text` with an ellipsis until it fits `width`, cutting only between
// UTF-8 sequences.
inline std::string fitText(cairo_t* cr, std::string text, double width) {
  if (textWidth(cr, text) <= width) return text;
  while (!text.empty()) {
    text.pop_back();
    while (!text.empty() && (static_cast<unsigned char>(text.back()) & 0xC0) == 0x80) {
      text.pop_back();
    }
    if (textWidth(cr, text + "…") <= width) return text + "…";
  }
  return text;
}

// Draws `text` anchored at (x, y): `align` 0 = left, 0.5 = centre, 1 = right;
// `baseline` true puts y on the baseline, else y is the middle of the capitals.
inline void drawText(cairo_t* cr, const std::string& text, double x, double y, double align = 0,
                     bool baseline = true) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  cairo_font_extents_t font;
  cairo_font_extents(cr, &font);
  const double dx = -align * extents.x_advance;
  const double dy = baseline ? 0 : font.ascent * 0.36;
  cairo_move_to(cr, x + dx, y + dy);
  cairo_show_text(cr, text.c_str());
}

inline void drawTextRotated(cairo_t* cr, const std::string& text, double x, double y) {
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, -std::numbers::pi / 2);
  drawText(cr, text, 0, 0, 0.5, false);
  cairo_restore(cr);
}

// Tick values at 1, 2, 2.5 or 5 times a power of ten, about `count` of them over [lo, hi].
inline std::vector<double> niceTicks(double lo, double hi, int count) {
  std::vector<double> ticks;
  const double span = hi - lo;
  if (!(span > 0) || count < 1) return ticks;
  const double raw = span / count;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  for (double v = std::ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
    ticks.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  }
  return ticks;
}

inline std::string formatFixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

// Decimals enough to tell neighbouring ticks `step` apart, and no more.
inline std::string tickLabel(double value, double step) {
  int decimals = 0;
  while (decimals < 6 && std::abs(step * std::pow(10.0, decimals) -
                                  std::round(step * std::pow(10.0, decimals))) > 1e-6) {
    ++decimals;
  }
  return formatFixed(value, decimals);
}

inline cairo_status_t appendBytes(void* closure, const unsigned char* data, unsigned int length) {
  auto* bytes = static_cast<std::vector<std::uint8_t>*>(closure);
  bytes->insert(bytes->end(), data, data + length);
  return CAIRO_STATUS_SUCCESS;
}

inline std::string cairoError(cairo_status_t status) {
  return std::string("cairo: ") + cairo_status_to_string(status);
}

}  // namespace bulgekit::picture
