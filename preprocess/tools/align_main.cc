// facemo-align: forced phone alignment (pocketsphinx) of an audio file, a take or a session with
// its transcript; --evaluate compares alignments with reference labels. docs/align.md; the stage
// itself is preprocess/align_stage.h.
#include <cstdio>

#include "core/cli.h"
#include "core/error.h"
#include "core/phonesets.h"
#include "preprocess/align_stage.h"

namespace fs = std::filesystem;
using namespace facemo;
using namespace facemo::preprocess;

int main(int argc, char** argv) {
  Cli cli("align",
          "Forced phone and word alignment of speech with its transcript (pocketsphinx, en-us), "
          "or --evaluate an alignment against reference labels.");
  AlignStageOptions s;
  AlignOptions& o = s.aligner;
  AlignEvalOptions e;
  bool evaluate = false, json = false, strict = false, pronounce = false;
  auto& app = cli.app();
  app.add_option("audio", s.audio, "audio or media file to align (any format FFmpeg reads)");
  app.add_option("--audio", s.audio, "the same, as an option");
  app.add_option("--text", s.text, "the transcript")->check(facemo::NonBlankText());
  app.add_option("--transcript", s.transcript, "a text file holding the transcript");
  app.add_option("--take", s.take, "align a take folder (transcript: its take.json sentence)");
  app.add_option("--session", s.session, "align every take of a session folder");
  app.add_option("-o,--out", s.out,
                 "output: OUT.TextGrid (+ OUT.json) for audio; a take or session folder");
  app.add_option("--dictionary", s.dictionary, "pronunciation dictionary (CMU format)")
      ->default_str(Lexicon::DefaultPath().string());
  app.add_option("--model", o.model_dir, "pocketsphinx acoustic model folder")
      ->capture_default_str();
  app.add_option("--grid-passes", o.grid_passes,
                 "frame grids averaged per boundary (1: plain pocketsphinx)")
      ->capture_default_str();
  app.add_option("--frame-rate", o.frame_rate, "decoder frames per second")
      ->check(CLI::IsMember({100, 160, 200, 320, 400}))
      ->capture_default_str();
  facemo::AddNegatedFlag(app, "--no-optional-silence", o.optional_silence,
                         "no pauses between words");
  facemo::AddNegatedFlag(app, "--no-letter-to-sound", o.letter_to_sound,
                         "fail on words missing from the dictionary instead of asking Festival");
  facemo::AddNegatedFlag(app, "--no-confidence", o.confidence, "skip the free phone loop (faster)");
  app.add_option("--threads", o.threads, "decoders in parallel")->capture_default_str();
  app.add_option("--corrections", s.corrections,
                 "boundary corrections table (--train-corrections makes one), 'festival' for the "
                 "shipped table of the synthetic performer's voice, or 'none'")
      ->capture_default_str();
  app.add_option("--train-corrections", e.train_corrections,
                 "with --evaluate: learn a corrections table from the hypothesis's errors "
                 "(align it with --corrections none) and write it here");
  app.add_flag("--strict", strict, "exit 1 when an alignment has low confidence");
  app.add_flag("--evaluate", evaluate, "compare --hypothesis with --reference");
  app.add_option("--reference", e.reference, "reference labels (file or folder)");
  app.add_option("--hypothesis", e.hypothesis, "hypothesis labels (file or folder)");
  app.add_option("--tier", e.reference_tier, "reference TextGrid/JSON tier")->capture_default_str();
  app.add_option("--hypothesis-tier", e.hypothesis_tier, "hypothesis tier")->capture_default_str();
  app.add_option("--reference-format", e.reference_format, "reference label format")
      ->check(CLI::IsMember({"auto", "textgrid", "lab", "htk", "segs", "json"}))
      ->capture_default_str();
  app.add_option("--hypothesis-format", e.hypothesis_format, "hypothesis label format")
      ->check(CLI::IsMember({"auto", "textgrid", "lab", "htk", "segs", "json"}))
      ->capture_default_str();
  app.add_option("--reference-phoneset", e.reference_phoneset, "reference phone set")
      ->check(CLI::IsMember(facemo::PhoneSetNames()))
      ->capture_default_str();
  app.add_option("--hypothesis-phoneset", e.hypothesis_phoneset, "hypothesis phone set")
      ->check(CLI::IsMember(facemo::PhoneSetNames()))
      ->capture_default_str();
  app.add_option("--plot", e.plot, "evaluation: histogram of boundary errors (.png or .svg)");
  app.add_flag("--json", json, "print the result as JSON on stdout");
  app.add_flag("--pronounce", pronounce,
               "print the transcript's words with their first pronunciation ('word PH ONES' "
               "lines; the dictionary, then Festival's letter-to-sound) and exit");

  return cli.Run(argc, argv, [&] {
    if (pronounce) {
      const std::string text = s.transcript.empty() ? s.text : ReadTranscript(s.transcript);
      for (const auto& [word, phones] : Pronounce(text, s.dictionary, o.letter_to_sound)) {
        std::printf("%s", word.c_str());
        for (const auto& ph : phones) std::printf(" %s", ph.c_str());
        std::printf("\n");
      }
      return;
    }
    if (evaluate) {
      const BoundaryEvaluation total = RunAlignEvaluation(e);
      if (json) {
        std::fputs(BoundaryEvaluationJson(total).c_str(), stdout);
      } else {
        std::printf(
            "%d files, %d reference phones, %zu boundaries\n"
            "mean |error| %.1f ms, median %.1f ms, mean signed %.1f ms\n"
            "within 10 ms %.1f %%, 20 ms %.1f %%, 25 ms %.1f %%, 50 ms %.1f %%\n"
            "phone error rate %.1f %% (%d substitutions, %d deletions, %d insertions)\n",
            total.files, total.reference_phones, total.errors_s.size(), total.mean_abs_ms,
            total.median_abs_ms, total.mean_signed_ms, 100 * total.within_10ms,
            100 * total.within_20ms, 100 * total.within_25ms, 100 * total.within_50ms,
            100 * total.phone_error_rate, total.substitutions, total.deletions, total.insertions);
      }
      return;
    }
    const AlignSummary r = RunAlign(s, cli.progress());
    if (json && !r.alignment_json.empty()) {
      std::fputs(r.alignment_json.c_str(), stdout);
    } else {
      std::printf("%s\n", (s.audio.empty() ? s.out : r.outputs.front()).c_str());
    }
    if (r.low_confidence && strict) throw Error("low-confidence alignment (--strict)");
  });
}
