// facemo-align: forced phone alignment (pocketsphinx) of an audio file, a take or a session with
// its transcript; --evaluate compares alignments with reference labels. docs/align.md.
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "core/cli.h"
#include "core/error.h"
#include "core/labels.h"
#include "core/numbers.h"
#include "core/plot.h"
#include "core/take.h"
#include "core/textgrid.h"
#include "preprocess/align.h"
#include "preprocess/align_eval.h"
#include "preprocess/decode.h"

namespace fs = std::filesystem;
using namespace facemo;
using namespace facemo::preprocess;

namespace {

TextGrid ToTextGrid(const Alignment& a) {
  TextGrid g;
  g.xmax_s = a.duration_s;
  TextGridTier words{"words", true, 0.0, a.duration_s, {}};
  double t = 0;
  for (const auto& w : a.words) {
    if (w.start_s > t) words.items.push_back({t, w.start_s, ""});
    words.items.push_back({w.start_s, w.end_s, w.label});
    t = w.end_s;
  }
  if (t < a.duration_s) words.items.push_back({t, a.duration_s, ""});
  TextGridTier phones{"phones", true, 0.0, a.duration_s, {}};
  for (const auto& p : a.phones) phones.items.push_back({p.start_s, p.end_s, p.label});
  g.tiers = {words, phones};
  return g;
}

std::vector<TimedLabel> Labels(const std::vector<AlignedUnit>& units) {
  std::vector<TimedLabel> out;
  for (const auto& u : units) out.push_back({u.start_s, u.end_s, u.label});
  return out;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open the transcript");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Alignment AlignAudioFile(Aligner& aligner, const fs::path& audio,
                         const std::vector<std::string>& words) {
  return WithContext(audio.string(), [&] {
    const DecodedAudio decoded = DecodeAudio(audio, 16000);
    Alignment a = aligner.Align(decoded.samples, words);
    if (decoded.source_rate_hz < 16000) {
      a.warnings.push_back("the audio was recorded at " + std::to_string(decoded.source_rate_hz) +
                           " Hz; the acoustic model expects 16 kHz or more, times are less "
                           "reliable");
    }
    return a;
  });
}

void Report(const fs::path& what, const Alignment& a) {
  for (const auto& w : a.warnings) LogWarning(what.string() + ": " + w);
  if (!a.letter_to_sound_words.empty()) {
    std::string list;
    for (const auto& w : a.letter_to_sound_words) list += " " + w;
    LogInfo(what.string() + ": pronounced by letter-to-sound:" + list);
  }
  LogInfo(what.string() + ": " + std::to_string(a.words.size()) + " words, " +
          std::to_string(a.phones.size()) + " phones, mean confidence " +
          FormatFixed(a.mean_confidence, 2));
}

// Aligns a take folder into a derived take with phones.lab, words.lab, alignment.TextGrid and
// alignment.json attached. Returns whether the alignment has low confidence.
bool AlignTake(Aligner& aligner, const fs::path& in, const fs::path& out, const std::string& text) {
  return WithContext("take " + in.string(), [&] {
    Take take = ReadTakeFolder(in);
    if (!take.audio) throw Error(in.string() + ": the take has no audio (take.wav)");
    const std::string transcript = text.empty() ? take.manifest.sentence : text;
    if (transcript.empty()) {
      ThrowFieldError((in / "take.json").string(), "sentence", "the transcript of the take",
                      "nothing (give --text)");
    }
    const auto words = TranscriptWords(transcript);
    Alignment a = AlignAudioFile(aligner, in / take.manifest.files.at("audio").path, words);
    Report(in, a);
    if (fs::exists(out / "take.json")) {
      throw UsageError(out.string() + ": a take already exists there (nothing is overwritten)");
    }
    fs::create_directories(out);
    WriteTextFileAtomically(out / "phones.lab", FormatLabelFile(Labels(a.phones)));
    WriteTextFileAtomically(out / "words.lab", FormatLabelFile(Labels(a.words)));
    WriteTextGrid(out / "alignment.TextGrid", ToTextGrid(a));
    WriteTextFileAtomically(out / "alignment.json", AlignmentJson(a, "take.wav", words));
    take.attachments["phones"] = "phones.lab";
    take.attachments["words"] = "words.lab";
    take.attachments["alignment_textgrid"] = "alignment.TextGrid";
    take.attachments["alignment"] = "alignment.json";
    WriteDerivedTakeFolder(in, out, take);
    return a.low_confidence;
  });
}

// Reference and hypothesis files paired by stem when both are folders.
std::vector<std::pair<fs::path, fs::path>> PairFiles(const fs::path& ref, const fs::path& hyp) {
  if (!fs::is_directory(ref) && !fs::is_directory(hyp)) return {{ref, hyp}};
  if (!fs::is_directory(ref) || !fs::is_directory(hyp)) {
    throw UsageError("--reference and --hypothesis: expected two files or two folders");
  }
  auto index = [](const fs::path& dir) {
    std::map<std::string, fs::path> m;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (!e.is_regular_file()) continue;
      const std::string ext = e.path().extension().string();
      if (ext == ".TextGrid" || ext == ".lab" || ext == ".segs" || ext == ".json") {
        m[e.path().stem().string()] = e.path();
      }
    }
    return m;
  };
  const auto r = index(ref), h = index(hyp);
  std::vector<std::pair<fs::path, fs::path>> pairs;
  for (const auto& [stem, path] : r) {
    auto it = h.find(stem);
    if (it == h.end()) {
      LogWarning(path.string() + ": no hypothesis named " + stem + ".* in " + hyp.string());
      continue;
    }
    pairs.emplace_back(path, it->second);
  }
  if (pairs.empty()) throw Error(ref.string() + ": no label file pairs with " + hyp.string());
  return pairs;
}

}  // namespace

int main(int argc, char** argv) {
  Cli cli("align",
          "Forced phone and word alignment of speech with its transcript (pocketsphinx, en-us), "
          "or --evaluate an alignment against reference labels.");
  std::string audio, text, transcript, take, session, output, dictionary;
  AlignOptions o;
  bool evaluate = false, json = false, strict = false;
  std::string reference, hypothesis, tier = "phones", hyp_tier = "phones", plot;
  std::string ref_format = "auto", hyp_format = "auto", ref_set = "arpabet", hyp_set = "arpabet";
  auto& app = cli.app();
  app.add_option("audio", audio, "audio or media file to align (any format FFmpeg reads)");
  app.add_option("--audio", audio, "the same, as an option");
  app.add_option("--text", text, "the transcript");
  app.add_option("--transcript", transcript, "a text file holding the transcript");
  app.add_option("--take", take, "align a take folder (transcript: its take.json sentence)");
  app.add_option("--session", session, "align every take of a session folder");
  app.add_option("-o,--out", output,
                 "output: OUT.TextGrid (+ OUT.json) for audio; a take or session folder");
  app.add_option("--dictionary", dictionary, "pronunciation dictionary (CMU format)")
      ->default_str(Lexicon::DefaultPath().string());
  app.add_option("--model", o.model_dir, "pocketsphinx acoustic model folder")
      ->capture_default_str();
  app.add_option("--grid-passes", o.grid_passes,
                 "frame grids averaged per boundary (1: plain pocketsphinx)")
      ->capture_default_str();
  app.add_option("--frame-rate", o.frame_rate, "decoder frames per second")
      ->check(CLI::IsMember({100, 160, 200, 320, 400}))
      ->capture_default_str();
  app.add_flag("!--no-optional-silence", o.optional_silence, "no pauses between words");
  app.add_flag("!--no-letter-to-sound", o.letter_to_sound,
               "fail on words missing from the dictionary instead of asking Festival");
  app.add_flag("!--no-confidence", o.confidence, "skip the free phone loop (faster)");
  app.add_option("--threads", o.threads, "decoders in parallel")->capture_default_str();
  std::string corrections = "none", train_corrections;
  app.add_option("--corrections", corrections,
                 "boundary corrections table (--train-corrections makes one), 'festival' for the "
                 "shipped table of the synthetic performer's voice, or 'none'")
      ->capture_default_str();
  app.add_option("--train-corrections", train_corrections,
                 "with --evaluate: learn a corrections table from the hypothesis's errors "
                 "(align it with --corrections none) and write it here");
  app.add_flag("--strict", strict, "exit 1 when an alignment has low confidence");
  app.add_flag("--evaluate", evaluate, "compare --hypothesis with --reference");
  app.add_option("--reference", reference, "reference labels (file or folder)");
  app.add_option("--hypothesis", hypothesis, "hypothesis labels (file or folder)");
  app.add_option("--tier", tier, "reference TextGrid/JSON tier")->capture_default_str();
  app.add_option("--hypothesis-tier", hyp_tier, "hypothesis tier")->capture_default_str();
  app.add_option("--reference-format", ref_format, "auto|textgrid|lab|htk|segs|json")
      ->capture_default_str();
  app.add_option("--hypothesis-format", hyp_format, "auto|textgrid|lab|htk|segs|json")
      ->capture_default_str();
  app.add_option("--reference-phoneset", ref_set, "arpabet|festival|timit|sampa|mocha")
      ->capture_default_str();
  app.add_option("--hypothesis-phoneset", hyp_set, "arpabet|festival|timit|sampa|mocha")
      ->capture_default_str();
  app.add_option("--plot", plot, "evaluation: histogram of boundary errors (.png or .svg)");
  app.add_flag("--json", json, "print the result as JSON on stdout");
  bool pronounce = false;
  app.add_flag("--pronounce", pronounce,
               "print the transcript's words with their first pronunciation ('word PH ONES' "
               "lines; the dictionary, then Festival's letter-to-sound) and exit");

  return cli.Run(argc, argv, [&] {
    if (pronounce) {
      if (!transcript.empty()) text = ReadText(transcript);
      if (text.empty()) throw UsageError("--pronounce needs --text or --transcript");
      const auto words = TranscriptWords(text);
      const Lexicon lex =
          Lexicon::Read(dictionary.empty() ? Lexicon::DefaultPath() : fs::path(dictionary));
      std::vector<std::string> missing;
      for (const auto& w : words)
        if (lex.Find(w).empty()) missing.push_back(w);
      std::map<std::string, Pronunciation> lts;
      if (!missing.empty()) {
        if (!o.letter_to_sound)
          throw Error("not in the dictionary: " + missing.front() + " (letter-to-sound is off)");
        lts = FestivalPronunciations(missing);
      }
      for (const auto& w : words) {
        const auto found = lex.Find(w);
        const Pronunciation& p = found.empty() ? lts.at(w) : found.front();
        std::printf("%s", w.c_str());
        for (const auto& ph : p) std::printf(" %s", ph.c_str());
        std::printf("\n");
      }
      return;
    }
    if (evaluate) {
      if (reference.empty() || hypothesis.empty()) {
        throw UsageError("--evaluate needs --reference and --hypothesis");
      }
      auto format = [](const std::string& name, const char* flag) {
        auto f = LabelFormatFromName(name);
        if (!f) throw UsageError(std::string(flag) + ": unknown format '" + name + "'");
        return *f;
      };
      auto set = [](const std::string& name, const char* flag) {
        auto s = PhoneSetFromName(name);
        if (!s) throw UsageError(std::string(flag) + ": unknown phone set '" + name + "'");
        return *s;
      };
      BoundaryEvaluation total;
      for (const auto& [r, h] : PairFiles(reference, hypothesis)) {
        const auto ref = ReadPhones({r, format(ref_format, "--reference-format"), tier,
                                     set(ref_set, "--reference-phoneset")});
        const auto hyp = ReadPhones({h, format(hyp_format, "--hypothesis-format"), hyp_tier,
                                     set(hyp_set, "--hypothesis-phoneset")});
        const auto e = EvaluateBoundaries(ref, hyp);
        LogVerbose(r.string() + ": mean " + FormatFixed(e.mean_abs_ms, 1) + " ms, " +
                   FormatFixed(100 * e.within_20ms, 1) + " % within 20 ms");
        total.Add(e);
      }
      total.Finish();
      if (!train_corrections.empty()) {
        BoundaryCorrections::Train(total.boundaries)
            .Write(train_corrections, "learned from " + std::to_string(total.boundaries.size()) +
                                          " boundaries of " + hypothesis + " against " + reference);
        LogInfo(train_corrections + ": learned from " + std::to_string(total.boundaries.size()) +
                " boundaries");
      }
      if (!plot.empty()) {
        std::vector<double> ms;
        for (double v : total.errors_s) ms.push_back(v * 1000);
        Plot p;
        p.panels.push_back({"boundary error, hypothesis - reference (" + std::to_string(ms.size()) +
                                " boundaries)",
                            "ms",
                            "boundaries",
                            {Histogram(ms, -60, 60, 48, "error")}});
        WritePlot(plot, p);
      }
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

    const int modes = !audio.empty() + !take.empty() + !session.empty();
    if (modes != 1) throw UsageError("give one of AUDIO, --take or --session");
    if (output.empty()) throw UsageError("-o/--out is required");
    if (!transcript.empty()) {
      if (!text.empty()) throw UsageError("give --text or --transcript, not both");
      text = ReadText(transcript);
    }
    o.corrections = corrections == "none"       ? fs::path()
                    : corrections == "festival" ? BoundaryCorrections::FestivalTablePath()
                                                : fs::path(corrections);
    const fs::path dict = dictionary.empty() ? Lexicon::DefaultPath() : fs::path(dictionary);
    Lexicon lexicon = Lexicon::Read(dict);
    Aligner aligner(std::move(lexicon), o);
    bool low = false;

    if (!audio.empty()) {
      if (text.empty()) throw UsageError("aligning AUDIO needs --text or --transcript");
      const auto words = TranscriptWords(text);
      const Alignment a = AlignAudioFile(aligner, audio, words);
      Report(audio, a);
      fs::path grid = output, js = output;
      if (fs::path(output).extension() == ".TextGrid") {
        js.replace_extension(".json");
      } else {
        grid += ".TextGrid";
        js += ".json";
      }
      if (grid.has_parent_path()) fs::create_directories(grid.parent_path());
      WriteTextGrid(grid, ToTextGrid(a));
      const std::string j = AlignmentJson(a, fs::path(audio).filename().string(), words);
      WriteTextFileAtomically(js, j);
      if (json) std::fputs(j.c_str(), stdout);
      low = a.low_confidence;
      if (!json) std::printf("%s\n", grid.c_str());
    } else if (!take.empty()) {
      low = AlignTake(aligner, take, output, text);
      std::printf("%s\n", output.c_str());
    } else {
      if (!text.empty()) throw UsageError("--session takes each take's own sentence, not --text");
      const auto takes = ListTakeFolders(session);
      if (takes.empty()) throw Error(session + ": no take folders (folders with take.json)");
      fs::create_directories(output);
      cli.progress().Begin("align", static_cast<int64_t>(takes.size()));
      for (const auto& t : takes) {
        low |= AlignTake(aligner, t, fs::path(output) / t.filename(), "");
        cli.progress().Advance();
      }
      cli.progress().End();
      std::printf("%s\n", output.c_str());
    }
    if (low && strict) throw Error("low-confidence alignment (--strict)");
  });
}
