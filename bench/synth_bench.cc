// Synthesis speed: facemo-bench-synth ALIGNED_SESSION learns the models from the session's
// sentences, then synthesises a one-minute utterance (the phones of the takes laid end to end)
// at 120 Hz: neutral speech (Algorithm 1), the expression (patch sampling), the blend, and the
// default face's weights (the retargeting solve), each timed, with the process's peak RSS. The
// baseline, in the same run, is a naive loop: for every frame, a scan over all phones to find the
// two around it and a linear mix of their key shapes (no model, no precomputation).

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "bench/bench_util.h"
#include "core/cli.h"
#include "core/face_model.h"
#include "core/take.h"
#include "core/visemes.h"
#include "learn/coarticulation.h"
#include "learn/expression_space.h"
#include "learn/key_visemes.h"
#include "synth/face_fit.h"
#include "synth/synthesis.h"

using facemo::bench::Seconds;

int main(int argc, char** argv) {
  using namespace facemo;
  using namespace facemo::learn;
  facemo::Cli cli("bench-synth",
                  "Synthesis benchmark (see bench/run): facemo-synth's steps on an aligned session "
                  "and a face; one JSON line on stdout.");
  std::string session, face_path;
  cli.app().add_option("session", session, "an aligned session folder")->required();
  cli.app().add_option("face", face_path, "the face (.glb)")->required();
  return cli.Run(argc, argv, [&] {
    std::vector<FaceTake> faces, neutral;
    std::vector<LipTake> lips;
    for (const auto& f : ListTakeFolders(session)) {
      faces.push_back(ReadFaceTake(f, DefaultExcludedMarkers()));
      if (faces.back().expression == "neutral") {
        lips.push_back(ReadLipTake(f, DefaultLipMarkers()));
        neutral.push_back(ReadFaceTake(f, {}));
      }
    }
    const CoarticulationModel coart = LearnCoarticulation(lips, CoartOptions{});
    const ExpressionSpace expr = LearnExpressionSpace(faces);
    const KeyVisemes keys = ExtractKeyVisemes(neutral, DefaultVisemeTable());
    // One minute of phones: the neutral takes' phones end to end.
    std::vector<TimedLabel> phones;
    double offset = 0;
    while (offset < 60.0) {
      for (const auto& t : neutral) {
        for (const auto& p : t.phones)
          phones.push_back({p.start_s + offset, p.end_s + offset, p.label});
        offset = phones.back().end_s;
        if (offset >= 60.0) break;
      }
    }
    const double rate = 120.0;
    const auto frames = static_cast<int64_t>(offset * rate) + 1;
    synth::SpeechResult speech;
    const double speech_s =
        Seconds([&] { speech = synth::SynthesizeSpeech(coart, keys, phones, rate, frames); });
    Eigen::MatrixXd d;
    const double expr_s = Seconds([&] {
      d = synth::ExpressionDisplacements(expr, "happy", keys.markers, frames,
                                         synth::PatchOptions{});
    });
    const double blend_s = Seconds([&] { speech.markers_mm += d; });  // intensity 1, in place
    const Eigen::MatrixXd& motion = speech.markers_mm;
    const FaceModel face = FaceModel::Load(face_path);
    Eigen::MatrixXd weights;
    const double fit_s = Seconds([&] {
      const auto mesh = face.morph_meshes().front();
      const synth::MarkerVertices map{mesh, face.MarkerVertices(mesh), {}};
      const auto fit = synth::PrepareFaceFit(face.Geometry(mesh), map, keys.markers,
                                             keys.visemes.at("sil").mean_mm);
      weights = synth::FitFaceWeights(fit, motion, rate);
    });
    // Baseline: the naive loop.
    Eigen::MatrixXd naive(keys.neutral_mean_mm.size(), frames);
    const double naive_s = Seconds([&] {
      for (int64_t f = 0; f < frames; ++f) {
        const double t = f / rate;
        size_t i = 0;
        for (size_t k = 0; k < phones.size(); ++k)
          if ((phones[k].start_s + phones[k].end_s) / 2 <= t) i = k;
        const size_t j = std::min(i + 1, phones.size() - 1);
        const double mi = (phones[i].start_s + phones[i].end_s) / 2,
                     mj = (phones[j].start_s + phones[j].end_s) / 2;
        const double u = j == i || mj <= mi ? 0.0 : std::clamp((t - mi) / (mj - mi), 0.0, 1.0);
        const auto* a = keys.ForPhone(phones[i].label);
        const auto* b = keys.ForPhone(phones[j].label);
        if (a == nullptr) a = keys.ForPhone("sil");
        if (b == nullptr) b = keys.ForPhone("sil");
        naive.col(f) = (1 - u) * a->mean_mm + u * b->mean_mm;
      }
    });
    const double total = speech_s + expr_s + blend_s;
    const nlohmann::json j = {{"utterance_s", offset},
                              {"phones", phones.size()},
                              {"frames", frames},
                              {"markers", keys.markers.size()},
                              {"speech_s", speech_s},
                              {"expression_s", expr_s},
                              {"blend_s", blend_s},
                              {"markers_total_s", total},
                              {"x_real_time", offset / total},
                              {"face_fit_s", fit_s},
                              {"face_targets", weights.rows()},
                              {"x_real_time_with_face", offset / (total + fit_s)},
                              {"naive_loop_s", naive_s},
                              {"naive_x_real_time", offset / naive_s},
                              {"peak_rss_mib", facemo::bench::PeakRssMiB()}};
    std::printf("%s\n", j.dump().c_str());
  });
}
