#include "core/plot.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/subprocess.h"

namespace facemo {
namespace {

// A file name for gnuplot: single quotes take everything literally but a quote, doubled.
std::string QuotePath(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out.push_back('\'');
    out.push_back(c);
  }
  return out + "'";
}

// A label in gnuplot's enhanced text.
std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out.push_back('\\');
    if (c == '_' || c == '^' || c == '{' || c == '}' || c == '@' || c == '&' || c == '~') {
      out += "\\\\";  // enhanced text reads _ ^ {} as markup: escape them
      out.push_back(c);
      continue;
    }
    out.push_back(c);
  }
  return out + "\"";
}

const char* StyleName(PlotSeries::Style s) {
  switch (s) {
    case PlotSeries::Style::kLines:
      return "lines";
    case PlotSeries::Style::kPoints:
      return "points pt 7 ps 0.5";
    case PlotSeries::Style::kLinesPoints:
      return "linespoints pt 7 ps 0.6";
    case PlotSeries::Style::kBoxes:
      return "boxes fs solid 0.6";
    case PlotSeries::Style::kSteps:
      return "steps";
  }
  return "lines";
}

}  // namespace

PlotSeries Histogram(const std::vector<double>& values, double lo, double hi, int bins,
                     const std::string& title) {
  PlotSeries s;
  s.title = title;
  s.style = PlotSeries::Style::kBoxes;
  bins = std::max(1, bins);
  const double w = (hi - lo) / bins;
  std::vector<double> counts(bins, 0.0);
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    const int b = std::clamp(static_cast<int>(std::floor((v - lo) / w)), 0, bins - 1);
    counts[b] += 1;
  }
  for (int b = 0; b < bins; ++b) {
    s.x.push_back(lo + (b + 0.5) * w);
    s.y.push_back(counts[b]);
  }
  return s;
}

bool WritePlot(const std::filesystem::path& path, const Plot& plot) {
  if (!ProgramAvailable("gnuplot")) {
    LogWarning(path.string() +
               ": not drawn, gnuplot is not installed (Debian package gnuplot-nox)");
    return false;
  }
  const std::string ext = path.extension().string();
  const bool svg = ext == ".svg";
  if (!svg && ext != ".png") {
    throw Error(path.string() + ": plot file name: expected .png or .svg, found '" + ext + "'");
  }
  const int height = plot.panel_height_px * std::max<size_t>(1, plot.panels.size());
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const auto tmp = TemporaryNameFor(path);
  std::ostringstream g;
  g << (svg ? "set terminal svg dynamic enhanced font 'sans,11' size "
            : "set terminal pngcairo enhanced font 'sans,10' size ")
    << plot.width_px << "," << height << "\n";
  g << "set output " << QuotePath(tmp.string()) << "\n";
  g << "set grid\nset key top right\n";
  if (plot.panels.size() > 1) g << "set multiplot layout " << plot.panels.size() << ",1\n";
  int block = 0;
  for (const auto& panel : plot.panels) {
    for (const auto& s : panel.series) {
      g << "$d" << block++ << " << EOD\n";
      for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          g << "\n";  // a break in the curve
          continue;
        }
        g << FormatFixed(s.x[i], 6) << " " << FormatFixed(s.y[i], 6) << "\n";
      }
      g << "EOD\n";
    }
  }
  block = 0;
  for (const auto& panel : plot.panels) {
    g << "set title " << Quote(panel.title) << "\n";
    g << "set xlabel " << Quote(panel.xlabel) << "\nset ylabel " << Quote(panel.ylabel) << "\n";
    bool log_y = panel.log_y;  // only when every value can be drawn on a log axis
    for (const auto& ser : panel.series) {
      for (double y : ser.y) log_y &= !std::isfinite(y) || y > 0;
    }
    g << (log_y ? "set logscale y\n" : "unset logscale y\n");
    g << "unset arrow\nunset label\n";
    for (size_t i = 0; i < panel.vertical_lines.size(); ++i) {
      const std::string x = FormatFixed(panel.vertical_lines[i], 6);
      g << "set arrow from " << x << ", graph 0 to " << x
        << ", graph 1 nohead dt 2 lc rgb 'gray50'\n";
      if (i < panel.vertical_labels.size() && !panel.vertical_labels[i].empty()) {
        g << "set label " << Quote(panel.vertical_labels[i]) << " at " << x
          << ", graph 1.025 center font ',8' textcolor rgb 'gray30'\n";
      }
    }
    bool any = false;
    g << "plot ";
    for (const auto& s : panel.series) {
      if (any) g << ", ";
      any = true;
      g << "$d" << block++ << " using 1:2 with " << StyleName(s.style) << " lw "
        << FormatFixed(s.width, 1);
      if (!s.color.empty()) g << " lc rgb " << Quote(s.color);
      g << " title " << Quote(s.title);
    }
    if (!any) g << "NaN notitle";
    g << "\n";
  }
  if (plot.panels.size() > 1) g << "unset multiplot\n";
  g << "set output\n";
  try {
    RunProcessChecked({"gnuplot"}, g.str());
    std::filesystem::rename(tmp, path);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    std::throw_with_nested(Error(path.string() + ": gnuplot could not draw the plot"));
  }
  return true;
}

}  // namespace facemo
