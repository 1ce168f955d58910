// Private to the picture layer's plotter (src/plot*.cpp): the scale every
// plot is drawn at, and the drawing of a laid-out plot.
#pragma once

#include <cairo.h>

#include "bulgekit/plot.h"

namespace bulgekit {

struct Metrics {
  double scale;   // font and line scale relative to the 1200 × 800 default
  double margin;  // around the picture and between panels
};

// The scale and margin for a plot of options.width × options.height.
Metrics metricsFor(const PlotOptions& options);

// Draws the whole plot of `definition` on `cr` in the panels of `layout`.
void drawPlot(cairo_t* cr, const Definition& definition, const PlotLayout& layout,
              const PlotOptions& options);

}  // namespace bulgekit
