#include "core/output_folder.h"

#include <string>
#include <system_error>

#include "core/error.h"

namespace facemo {

namespace fs = std::filesystem;

OutputFolder::OutputFolder(const fs::path& path, const std::string& subfolder)
    : final_(path), partial_(path.string() + ".partial") {
  if (fs::exists(final_) && !(fs::is_directory(final_) && fs::is_empty(final_)))
    throw Error(final_.string() + ": exists and is not empty (nothing is overwritten)");
  // A .partial folder of a run that died is not a result: it goes before this run builds its own.
  std::error_code ec;
  fs::remove_all(partial_, ec);
  std::error_code still;
  if (ec && fs::exists(partial_, still)) {
    throw Error(final_.string() + ": cannot remove the unfinished output folder " +
                partial_.string() + ": " + ec.message());
  }
  fs::create_directories(subfolder.empty() ? partial_ : partial_ / subfolder, ec);
  if (ec) {
    throw Error(final_.string() + ": cannot create the output folder (built as " +
                partial_.string() + "): " + ec.message());
  }
}

OutputFolder::~OutputFolder() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(partial_, ec);
  }
}

void OutputFolder::Commit() {
  if (fs::exists(final_)) fs::remove(final_);  // empty
  fs::rename(partial_, final_);
  committed_ = true;
}

}  // namespace facemo
