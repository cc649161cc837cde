// facemo-info PATH...: a first look at any file or folder of the chain (core/info.h).
#include <cstdio>
#include <iostream>

#include "core/cli.h"
#include "core/info.h"

int main(int argc, char** argv) {
  facemo::Cli cli("info",
                  "Summarise C3D, TRC, audio and media files, label files and TextGrids (-v: "
                  "their intervals), facemo's JSON files, take folders and session folders.");
  std::vector<std::string> paths;
  bool json = false;
  cli.app().add_option("path", paths, "files or folders to describe")->required();
  cli.app().add_flag("--json", json, "print JSON (one object per path, as a JSON array)");
  return cli.Run(argc, argv, [&] {
    nlohmann::json all = nlohmann::json::array();
    cli.progress().Begin("describe", static_cast<int64_t>(paths.size()));
    for (const auto& p : paths) {
      const nlohmann::json info = facemo::DescribePath(p);
      if (json)
        all.push_back(info);
      else
        std::cout << facemo::FormatInfo(info, facemo::GetLogLevel() == facemo::LogLevel::kVerbose);
    }
    if (json) std::cout << (all.size() == 1 ? all[0] : all).dump(2) << "\n";
  });
}
