// Alignment speed: facemo-bench-align SESSION MODE aligns every take of a performer session and
// prints one JSON line (audio seconds per wall second, peak RSS, accuracy against the truth).
// MODE: "facemo" (defaults: free-loop confidences, two threads), "facemo-2grids" (two frame
// grids averaged) or "plain"
// (pocketsphinx's phone grammar alone: one grid, no confidences, one thread), the baseline.

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "core/media.h"
#include "core/take.h"
#include "preprocess/align.h"
#include "preprocess/align_eval.h"

int main(int argc, char** argv) {
  using namespace facemo;
  using namespace facemo::preprocess;
  Cli cli("bench-align",
          "Alignment benchmark (see bench/run): facemo's aligner beside plain pocketsphinx on a "
          "session with truth phones; one JSON line on stdout.");
  std::string session, mode;
  cli.app().add_option("session", session, "a session of takes with truth/phones.lab")->required();
  cli.app()
      .add_option("mode", mode, "facemo, facemo-2grids or plain")
      ->required()
      ->check(CLI::IsMember({"facemo", "facemo-2grids", "plain"}));
  return cli.Run(argc, argv, [&] {
    AlignOptions o;
    if (mode == "plain") {
      o.grid_passes = 1;
      o.confidence = false;
      o.threads = 1;
    } else {
      o.corrections = BoundaryCorrections::FestivalTablePath();
      if (mode == "facemo-2grids") o.grid_passes = 2;
    }
    struct Item {
      std::vector<float> samples;
      std::vector<std::string> words;
      std::vector<TimedLabel> truth;
    };
    std::vector<Item> items;
    double audio_s = 0;
    for (const auto& t : ListTakeFolders(session)) {
      const Take take = ReadTakeFolder(t, {.verify_checksums = false, .read_audio = false});
      Item it{DecodeAudio(t / "take.wav", 16000).samples, TranscriptWords(take.manifest.sentence),
              ReadPhones({t / "truth/phones.lab"})};
      audio_s += static_cast<double>(it.samples.size()) / 16000;
      items.push_back(std::move(it));
    }
    const auto t0 = std::chrono::steady_clock::now();
    Aligner aligner(Lexicon::Read(Lexicon::DefaultPath()), o);
    BoundaryEvaluation e;
    for (const auto& it : items) {
      const Alignment a = aligner.Align(it.samples, it.words);
      std::vector<TimedLabel> hyp;
      for (const auto& p : a.phones) hyp.push_back({p.start_s, p.end_s, p.label});
      e.Add(EvaluateBoundaries(it.truth, hyp));
    }
    e.Finish();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const nlohmann::json j = {{"mode", mode},
                              {"takes", items.size()},
                              {"audio_s", audio_s},
                              {"seconds", seconds},
                              {"x_real_time", audio_s / seconds},
                              {"mean_abs_ms", e.mean_abs_ms},
                              {"within_20ms", e.within_20ms},
                              {"peak_rss_mib", facemo::bench::PeakRssMiB()}};
    std::printf("%s\n", j.dump().c_str());
  });
}
