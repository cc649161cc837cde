// An output folder built whole or not at all: the stage writes into FOLDER.partial, Commit()
// renames it to FOLDER; a run that throws leaves nothing behind. A FOLDER that exists and is not
// empty is refused (nothing is ever overwritten).
#pragma once

#include <filesystem>
#include <string>

namespace facemo {

class OutputFolder {
 public:
  // Throws facemo::Error when `path` exists and is not empty; creates path.partial (and
  // `subfolder` in it when given, e.g. "plots").
  explicit OutputFolder(const std::filesystem::path& path, const std::string& subfolder = "");
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& partial() const { return partial_; }
  const std::filesystem::path& path() const { return final_; }
  void Commit();

 private:
  std::filesystem::path final_, partial_;
  bool committed_ = false;
};

}  // namespace facemo
