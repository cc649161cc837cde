// Plots for reports (curves, scatter points, histograms) drawn by gnuplot into PNG or SVG, the
// format chosen by the file's extension. Data goes to gnuplot inline; the image is written to a
// temporary name and renamed. Without gnuplot, plots are skipped with a warning, never an error.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace facemo {

struct PlotSeries {
  std::string title;
  std::vector<double> x, y;
  enum class Style { kLines, kPoints, kLinesPoints, kBoxes, kSteps } style = Style::kLines;
  std::string color;  // gnuplot colour name or "#rrggbb"; empty: gnuplot's sequence
  double width = 1.5;
};

struct PlotPanel {
  std::string title, xlabel, ylabel;
  std::vector<PlotSeries> series;
  bool log_y = false;
  std::vector<double> vertical_lines;  // x positions of dashed markers (for example boundaries)
  std::vector<std::string> vertical_labels;  // optional: a label at the top of each line (phones)
};

struct Plot {
  std::vector<PlotPanel> panels;  // stacked top to bottom
  int width_px = 900;
  int panel_height_px = 320;
};

// Writes `path` (.png or .svg). Returns false (after a warning) when gnuplot is not installed;
// throws facemo::Error naming the file if gnuplot fails.
bool WritePlot(const std::filesystem::path& path, const Plot& plot);

// A histogram of `values` as a boxes series with `bins` equal bins over [lo, hi].
PlotSeries Histogram(const std::vector<double>& values, double lo, double hi, int bins,
                     const std::string& title);

}  // namespace facemo
