// bulgekit/plot.h: a picture of one bulge definition, drawn with cairo.
//
// The plot shows what the Section editor shows, without a display: one panel
// per section, with p along the bone horizontally (0 = the joint, 1 = the child
// joint) and the outward offset vertically, each keypoint's circle icon on the
// bone and its X icon at (x, y) joined by an arrow for the cluster's motion,
// and the deformer's own interpolated profile (bulgekit/profile.h) through the
// X icons. A cross-section panel shows a unit ring around the bone at p = 0.25,
// 0.5 and 0.75, bulged by the whole definition (every section blended around
// the bone), looking down the bone from the joint. docs/pictures.md describes
// each element.
//
// The library writes to memory only: the caller decides where the bytes go.
// Nothing here throws; failures are returned as a message.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"

namespace bulgekit {

enum class PlotFormat { kPng, kSvg };

// The format a file name asks for: ".png" or ".svg" (any case); nullopt otherwise.
[[nodiscard]] std::optional<PlotFormat> plotFormatForPath(std::string_view path);

inline constexpr int kMinPlotSize = 200;
inline constexpr int kMaxPlotSize = 16384;

struct PlotOptions {
  int width = 1200;  // pixels (SVG: CSS pixels), kMinPlotSize..kMaxPlotSize
  int height = 800;
  PlotFormat format = PlotFormat::kPng;
};

// A rectangle in picture pixels; (0, 0) is the top-left corner of the picture.
struct PlotRect {
  double x = 0;
  double y = 0;
  double width = 0;
  double height = 0;
};

// Where one panel's data lands in the picture. For a section panel the data
// coordinates are (p or x, outward offset), in bone lengths; for the
// cross-section panel they are (toward θ = 90°, toward θ = 0°) in units of the
// ring's radius, with equal scales on both axes.
struct PlotPanel {
  int section = -1;  // index in Definition::sections; -1 for the cross-section panel
  PlotRect frame;    // the panel's box: its title, ticks and labels included
  PlotRect area;     // the plotting area, inside the axes
  double x_min = 0;  // the data range that fills `area`
  double x_max = 1;
  double y_min = 0;
  double y_max = 1;

  // The picture position (continuous pixel coordinates, y down) of data point (x, y).
  [[nodiscard]] std::array<double, 2> toPixel(double x, double y) const;
};

struct PlotLayout {
  PlotRect title;                   // the band that holds the title and the key
  std::vector<PlotPanel> sections;  // one per section, in the definition's order
  PlotPanel cross_section;          // section == -1
};

// Where plotDefinition puts each panel for this definition and these options,
// so that callers (and tests) can map profile values to pixels. The section
// panels share one data range, so their heights compare at a glance.
[[nodiscard]] PlotLayout plotLayout(const Definition& definition, const PlotOptions& options = {});

// How much the cross-section panel magnifies the outward offsets so that a
// small bulge still shows: 1 when the largest |out| at the panel's p values is
// 0.15 bone lengths or more, else the largest of 2, 5, 10, 20, 50, 100 that
// keeps it under 0.4. The panel says so ("offsets ×5").
[[nodiscard]] double crossSectionMagnification(const Definition& definition);

// The ring radii plotted in the cross-section panel at `p`: for each θ in
// `theta_degrees`, max(0, 1 + magnification · out(p, θ)) of the whole
// definition, all sections blended around the bone (the along-the-bone part of
// the motion is not shown there).
[[nodiscard]] std::vector<double> crossSectionRadii(const Definition& definition, double p,
                                                    const std::vector<double>& theta_degrees,
                                                    double magnification = 1.0);

// The p values of the cross-section panel's rings.
inline constexpr std::array<double, 3> kCrossSectionP = {0.25, 0.5, 0.75};

struct PlotResult {
  std::vector<std::uint8_t> bytes;      // the PNG or SVG file; empty on failure
  std::vector<Diagnostic> diagnostics;  // why it failed, when it did
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Draws `definition` (titled with its name and code) as a PNG or an SVG
// document in memory. Fails, with a message, when the size is outside
// kMinPlotSize..kMaxPlotSize, the definition has no section, a value is not
// finite, or cairo fails.
[[nodiscard]] PlotResult plotDefinition(const Definition& definition,
                                        const PlotOptions& options = {});

}  // namespace bulgekit
