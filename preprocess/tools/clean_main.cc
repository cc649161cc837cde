// facemo-clean TAKE -o TAKE_CLEAN: gap filling and spike removal with provenance (docs/clean.md).
#include <cstdio>

#include "core/cli.h"
#include "core/take.h"
#include "preprocess/clean.h"

int main(int argc, char** argv) {
  facemo::Cli cli("clean",
                  "Fill marker gaps (cubic spline, rigid body, low-rank PCA; 'auto' picks per gap "
                  "by hiding known frames) and remove spikes. Filled samples keep their flags.");
  facemo::preprocess::CleanOptions o;
  std::string input, output, method = "auto";
  bool no_spikes = false;
  auto& app = cli.app();
  app.add_option("take", input, "take folder to clean")->required();
  app.add_option("-o,--out", output, "take folder to write")->required();
  app.add_option("--method", method, "auto, spline, rigid or pca")
      ->check(CLI::IsMember({"auto", "spline", "rigid", "pca"}))
      ->capture_default_str();
  app.add_option("--max-gap", o.max_gap_frames, "longest gap filled, frames; longer ones stay gaps")
      ->capture_default_str();
  app.add_flag("--keep-spikes", no_spikes, "do not detect and refill spikes");
  app.add_option("--pca-window", o.pca_window_s,
                 "the low-rank fill learns from the frames this near a gap, s")
      ->capture_default_str();
  app.add_option("--hidden-windows", o.hidden_windows,
                 "auto: known stretches hidden on each side of a gap to test the methods")
      ->capture_default_str();
  app.add_option("--rigid", o.rigid_markers,
                 "rigid marker labels (for the rigid-body fill), space or comma separated")
      ->delimiter(',')
      ->capture_default_str();
  return cli.Run(argc, argv, [&] {
    o.method = method == "spline"  ? facemo::preprocess::FillMethod::kSpline
               : method == "rigid" ? facemo::preprocess::FillMethod::kRigid
               : method == "pca"   ? facemo::preprocess::FillMethod::kPca
                                   : facemo::preprocess::FillMethod::kAuto;
    o.remove_spikes = !no_spikes;
    facemo::Take take = facemo::ReadTakeFolder(input);
    const auto report = facemo::preprocess::Clean(take.markers, o, cli.progress());
    nlohmann::json gaps = nlohmann::json::array();
    for (const auto& g : report.gaps) {
      gaps.push_back({{"marker", g.marker},
                      {"first_frame_index", g.first_frame_index},
                      {"frames", g.frames},
                      {"method", g.method},
                      {"estimated_rms_mm", g.estimated_rms_mm},
                      {"hidden_rms_mm", g.hidden_rms_mm},
                      {"spike", g.spike}});
    }
    take.manifest.extra["clean"] = {{"from", input},
                                    {"method", method},
                                    {"max_gap_frames", o.max_gap_frames},
                                    {"pca_window_s", o.pca_window_s},
                                    {"hidden_windows", o.hidden_windows},
                                    {"spikes_removed", report.spikes_removed},
                                    {"samples_filled", report.samples_filled},
                                    {"gaps_left", report.gaps_left},
                                    {"gaps", gaps}};
    facemo::WriteDerivedTakeFolder(input, output, take);
    std::printf("%s\n", output.c_str());
    facemo::LogInfo("filled " + std::to_string(report.samples_filled) + " samples in " +
                    std::to_string(report.gaps.size() - static_cast<size_t>(report.gaps_left)) +
                    " gaps, removed " + std::to_string(report.spikes_removed) + " spikes, left " +
                    std::to_string(report.gaps_left) + " gaps");
  });
}
