#include "synth/viewer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <vector>

#include "core/atomic_file.h"
#include "core/base64.h"
#include "core/error.h"
#include "core/phonesets.h"
#include "synth/viewer_page.h"

namespace facemo::synth {
namespace {

constexpr size_t kMaxEmbedded = size_t{1} << 30;  // the browser decodes it in memory

// The file's bytes as base64, refused past kMaxEmbedded before anything is allocated.
std::string Base64Of(const std::filesystem::path& page, const std::filesystem::path& file) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(file, ec);
  if (ec) throw Error(page.string() + ": cannot read " + file.string() + ": " + ec.message());
  if (size > kMaxEmbedded) {
    throw Error(page.string() + ": " + file.string() + " of " + std::to_string(size) +
                " bytes is more than a viewer page embeds (1 GiB)");
  }
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  std::ifstream in(file, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw Error(page.string() + ": cannot read " + file.string());
  return Base64Encode(bytes);
}

// Whether a GLB's JSON lists KHR_texture_basisu among its extensions.
bool UsesKtx2(const std::filesystem::path& page, const std::filesystem::path& glb) {
  std::ifstream in(glb, std::ios::binary);
  char header[20];
  if (!in.read(header, 20) || std::string_view(header, 4) != "glTF")
    throw Error(page.string() + ": " + glb.string() + " is not a binary glTF");
  uint32_t length = 0;
  std::memcpy(&length, header + 12, 4);
  std::error_code ec;
  const auto size = std::filesystem::file_size(glb, ec);
  if (ec || length > size) throw Error(page.string() + ": " + glb.string() + ": a truncated GLB");
  std::string json(length, '\0');
  in.read(json.data(), length);
  return json.find("\"KHR_texture_basisu\"") != std::string::npos;
}

// Replaces the first "@NAME@" of page by value (the template holds each once).
void Fill(std::string& page, const std::string& name, const std::string& value) {
  const std::string key = "@" + name + "@";
  const size_t at = page.find(key);
  if (at == std::string::npos) throw Error("the viewer template has no " + key);
  page.replace(at, key.size(), value);
}

}  // namespace

bool ViewerAvailable() { return !ViewerPageChunks().empty(); }

std::vector<int> MostActiveRows(const Eigen::MatrixXf& weights, int k) {
  std::vector<int> order(static_cast<size_t>(weights.rows()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return weights.row(a).cwiseAbs().sum() > weights.row(b).cwiseAbs().sum();
  });
  order.resize(std::min(order.size(), static_cast<size_t>(std::max(k, 0))));
  return order;
}

void WriteViewer(const std::filesystem::path& path, const ViewerContent& c) {
  if (!ViewerAvailable()) {
    throw Error(path.string() +
                ": this facemo-synth was built without three.js, so it has no viewer to write "
                "(./facemo installs three.js and esbuild into .tools/ and rebuilds)");
  }
  if (c.curves.rows() != static_cast<Eigen::Index>(c.curve_names.size()))
    throw Error(path.string() + ": the viewer's curves and their names differ in number");
  nlohmann::json data;
  data["title"] = c.title;
  data["duration_s"] = c.duration_s;
  data["has_audio"] = !c.wav.empty();
  data["animation"] = c.animation;
  data["phones"] = nlohmann::json::array();
  data["pauses"] = nlohmann::json::array();
  for (const auto& p : c.phones) {
    data["phones"].push_back({p.start_s, p.end_s, p.label});
    if (IsPauseLabel(p.label) &&
        std::find(data["pauses"].begin(), data["pauses"].end(), p.label) == data["pauses"].end())
      data["pauses"].push_back(p.label);
  }
  data["curves"] = {{"names", c.curve_names}, {"rate_hz", c.curve_rate_hz}, {"values", {}}};
  for (Eigen::Index r = 0; r < c.curves.rows(); ++r) {
    std::vector<double> row(static_cast<size_t>(c.curves.cols()));
    // Three decimals are a tenth of a pixel on the drawn curves; the page stays small.
    for (Eigen::Index f = 0; f < c.curves.cols(); ++f)
      row[static_cast<size_t>(f)] = std::round(c.curves(r, f) * 1000.0) / 1000.0;
    data["curves"]["values"].push_back(row);
  }
  // ASCII JSON with "</" written "<\/" cannot end the script element that holds it.
  std::string json = data.dump(-1, ' ', true);
  for (size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at + 3))
    json.replace(at, 2, "<\\/");

  std::string page;
  for (const auto& chunk : ViewerPageChunks()) page += chunk;
  // From the last placeholder to the first, so that each one found is the template's, never text
  // inside what was filled in.
  // A head with KTX2 textures gets three.js's Basis transcoder (KTX2Loader runs it in a worker).
  const bool basis = UsesKtx2(path, c.glb);
  std::string js, wasm;
  if (basis) {
    for (const auto& chunk : ViewerBasisTranscoderJs()) js += chunk;
    for (const auto& chunk : ViewerBasisTranscoderWasm()) wasm += chunk;
    if (js.empty() || wasm.empty())
      throw Error(
          path.string() + ": " + c.glb.string() +
          " has KTX2 textures and this build has no Basis transcoder to show them (three.js "
          "was not in .tools/ when it was built)");
  }
  Fill(page, "FACEMO_BASIS_WASM", wasm);
  Fill(page, "FACEMO_BASIS_JS", js);
  Fill(page, "FACEMO_GLB", Base64Of(path, c.glb));
  Fill(page, "FACEMO_DATA", json);
  // No src at all without speech (an empty one would load the page itself as audio).
  Fill(page, "FACEMO_AUDIO",
       c.wav.empty() ? "" : " src=\"data:audio/wav;base64," + Base64Of(path, c.wav) + "\"");
  WriteTextFileAtomically(path, page);
}

}  // namespace facemo::synth
