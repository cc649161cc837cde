#include "preprocess/align_stage.h"

#include <fstream>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/labels.h"
#include "core/log.h"
#include "core/media.h"
#include "core/numbers.h"
#include "core/plot.h"
#include "core/take.h"
#include "core/textgrid.h"
#include "preprocess/boundary_corrections.h"

namespace facemo::preprocess {
namespace {

namespace fs = std::filesystem;

std::vector<TimedLabel> Labels(const std::vector<AlignedUnit>& units) {
  std::vector<TimedLabel> out;
  for (const auto& u : units) out.push_back({u.start_s, u.end_s, u.label});
  return out;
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

// An output take folder must not exist yet: checked before any work and again before writing.
void RefuseExistingTake(const fs::path& out) {
  if (fs::exists(out / "take.json"))
    throw Error(out.string() + ": a take already exists there (nothing is overwritten)");
}

LabelFormat FormatOption(const std::string& name, const char* flag) {
  const auto f = LabelFormatFromName(name);
  if (!f) throw UsageError(std::string(flag) + ": unknown format '" + name + "'");
  return *f;
}

PhoneSet PhoneSetOption(const std::string& name, const char* flag) {
  const auto s = PhoneSetFromName(name);
  if (!s) throw UsageError(std::string(flag) + ": unknown phone set '" + name + "'");
  return *s;
}

Lexicon ReadLexicon(const fs::path& dictionary) {
  return Lexicon::Read(dictionary.empty() ? Lexicon::DefaultPath() : dictionary);
}

}  // namespace

std::string ReadTranscript(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open the transcript");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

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
    RefuseExistingTake(out);
    for (const char* kind : {"phones", "words"}) {
      if (take.attachments.count(kind))
        LogWarning(in.string() + ": its own " + kind + " (" + take.attachments.at(kind) +
                   ", e.g. an import's reference labels) are replaced by the alignment's in " +
                   out.string() + "; " + in.string() + " keeps them");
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

void AlignStageOptions::Check() const {
  const int modes = !audio.empty() + !take.empty() + !session.empty();
  if (modes != 1) throw UsageError("give one of AUDIO, --take or --session");
  if (out.empty()) throw UsageError("-o/--out is required");
  if (!transcript.empty() && !text.empty())
    throw UsageError("give --text or --transcript, not both");
  if (!audio.empty() && text.empty() && transcript.empty())
    throw UsageError("aligning " + audio.string() +
                     " needs its transcript: --text or --transcript");
  if (!session.empty() && (!text.empty() || !transcript.empty()))
    throw UsageError("--session takes each take's own sentence, not --text");
}

AlignSummary RunAlign(const AlignStageOptions& o, Progress& progress) {
  o.Check();
  // The outputs first: nothing is aligned that could not be written.
  std::vector<fs::path> takes;
  if (!o.take.empty()) RefuseExistingTake(o.out);
  if (!o.session.empty()) {
    takes = ListTakeFolders(o.session);
    if (takes.empty())
      throw Error(o.session.string() + ": no take folders (folders with take.json)");
    for (const auto& t : takes) RefuseExistingTake(o.out / t.filename());
  }
  const std::string text = o.transcript.empty() ? o.text : ReadTranscript(o.transcript);
  AlignOptions aligner_options = o.aligner;
  aligner_options.corrections = o.corrections == "none" ? fs::path()
                                : o.corrections == "festival"
                                    ? BoundaryCorrections::FestivalTablePath()
                                    : fs::path(o.corrections);
  Aligner aligner(ReadLexicon(o.dictionary), aligner_options);
  AlignSummary s;
  if (!o.audio.empty()) {
    const auto words = TranscriptWords(text);
    const Alignment a = AlignAudioFile(aligner, o.audio, words);
    Report(o.audio, a);
    fs::path grid = o.out, js = o.out;
    if (o.out.extension() == ".TextGrid") {
      js.replace_extension(".json");
    } else {
      grid += ".TextGrid";
      js += ".json";
    }
    if (grid.has_parent_path()) fs::create_directories(grid.parent_path());
    WriteTextGrid(grid, ToTextGrid(a));
    s.alignment_json = AlignmentJson(a, o.audio.filename().string(), words);
    WriteTextFileAtomically(js, s.alignment_json);
    s.low_confidence = a.low_confidence;
    s.outputs.push_back(grid);
  } else if (!o.take.empty()) {
    s.low_confidence = AlignTake(aligner, o.take, o.out, text);
    s.outputs.push_back(o.out);
  } else {
    fs::create_directories(o.out);
    progress.Begin("align", static_cast<int64_t>(takes.size()));
    for (const auto& t : takes) {
      s.low_confidence |= AlignTake(aligner, t, o.out / t.filename(), "");
      s.outputs.push_back(o.out / t.filename());
      progress.Advance();
    }
    progress.End();
  }
  return s;
}

void AlignEvalOptions::Check() const {
  if (reference.empty() || hypothesis.empty())
    throw UsageError("--evaluate needs --reference and --hypothesis");
  FormatOption(reference_format, "--reference-format");
  FormatOption(hypothesis_format, "--hypothesis-format");
  PhoneSetOption(reference_phoneset, "--reference-phoneset");
  PhoneSetOption(hypothesis_phoneset, "--hypothesis-phoneset");
}

BoundaryEvaluation RunAlignEvaluation(const AlignEvalOptions& o) {
  o.Check();
  const PhoneFile ref_file{{},
                           FormatOption(o.reference_format, "--reference-format"),
                           o.reference_tier,
                           PhoneSetOption(o.reference_phoneset, "--reference-phoneset")};
  const PhoneFile hyp_file{{},
                           FormatOption(o.hypothesis_format, "--hypothesis-format"),
                           o.hypothesis_tier,
                           PhoneSetOption(o.hypothesis_phoneset, "--hypothesis-phoneset")};
  BoundaryEvaluation total;
  for (const auto& [r, h] : PairFiles(o.reference, o.hypothesis)) {
    PhoneFile rf = ref_file, hf = hyp_file;
    rf.path = r, hf.path = h;
    const auto e = EvaluateBoundaries(ReadPhones(rf), ReadPhones(hf));
    LogVerbose(r.string() + ": mean " + FormatFixed(e.mean_abs_ms, 1) + " ms, " +
               FormatFixed(100 * e.within_20ms, 1) + " % within 20 ms");
    total.Add(e);
  }
  total.Finish();
  if (!o.train_corrections.empty()) {
    BoundaryCorrections::Train(total.boundaries)
        .Write(o.train_corrections, "learned from " + std::to_string(total.boundaries.size()) +
                                        " boundaries of " + o.hypothesis.string() + " against " +
                                        o.reference.string());
    LogInfo(o.train_corrections.string() + ": learned from " +
            std::to_string(total.boundaries.size()) + " boundaries");
  }
  if (!o.plot.empty()) {
    std::vector<double> ms;
    for (double v : total.errors_s) ms.push_back(v * 1000);
    Plot p;
    p.panels.push_back(
        {"boundary error, hypothesis - reference (" + std::to_string(ms.size()) + " boundaries)",
         "ms",
         "boundaries",
         {Histogram(ms, -60, 60, 48, "error")}});
    WritePlot(o.plot, p);
  }
  return total;
}

std::vector<std::pair<std::string, Pronunciation>> Pronounce(const std::string& text,
                                                             const fs::path& dictionary,
                                                             bool letter_to_sound) {
  if (text.empty()) throw UsageError("--pronounce needs --text or --transcript");
  const auto words = TranscriptWords(text);
  const Lexicon lex = ReadLexicon(dictionary);
  std::vector<std::string> missing;
  for (const auto& w : words)
    if (lex.Find(w).empty()) missing.push_back(w);
  std::map<std::string, Pronunciation> lts;
  if (!missing.empty()) {
    if (!letter_to_sound)
      throw Error("not in the dictionary: " + missing.front() + " (letter-to-sound is off)");
    lts = FestivalPronunciations(missing);
  }
  std::vector<std::pair<std::string, Pronunciation>> out;
  for (const auto& w : words) {
    const auto found = lex.Find(w);
    out.emplace_back(w, found.empty() ? lts.at(w) : found.front());
  }
  return out;
}

}  // namespace facemo::preprocess
