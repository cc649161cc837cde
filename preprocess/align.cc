#include "preprocess/align.h"

#include <pocketsphinx.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fsg_model.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/numbers.h"
#include "core/phonesets.h"

namespace facemo::preprocess {
namespace align_detail {

// One recognised unit of one decode: its label and first/last frame (inclusive).
struct Segment {
  std::string label;
  int first_frame = 0;
  int last_frame = 0;
};

// The path through the transcript that the first pass chose: one pronunciation per word and
// whether a pause precedes each word (index words.size(): the trailing pause).
struct Path {
  std::vector<std::vector<std::string>> phones_of_word;
  std::vector<bool> pause_before;
};

}  // namespace align_detail

using align_detail::Path;
using align_detail::Segment;

namespace {

constexpr int kRate = 16000;
constexpr int kMinFramesPerPhone = 3;  // three emitting states, no skips
constexpr const char* kPause = "sil";
constexpr const char* kPauseModel = "SIL";

constexpr double kWindowS = 0.025625;  // the model's -wlen

std::once_flag quiet_once;

}  // namespace

struct Aligner::Decoder {
  ps_decoder_t* ps = nullptr;
  bool phone_loop_loaded = false;

  // extra: further decoder arguments (the free phone loop's faster settings).
  Decoder(const AlignOptions& o, const std::set<std::string>& phones,
          const std::vector<std::string>& extra = {}) {
    std::call_once(quiet_once, [] { err_set_logfp(nullptr); });
    const std::string hmm = o.model_dir.string();
    const std::string frate = std::to_string(o.frame_rate);
    std::vector<std::string> args = {
        "-hmm",          hmm,  "-frate",    frate, "-remove_silence", "no",
        "-fsgusefiller", "no", "-bestpath", "no",  "-logfn",          "/dev/null"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    cmd_ln_t* config =
        cmd_ln_parse_r(nullptr, ps_args(), static_cast<int>(argv.size()), argv.data(), TRUE);
    if (config == nullptr) throw Error("pocketsphinx: cannot build the decoder configuration");
    ps = ps_init(config);
    cmd_ln_free_r(config);
    if (ps == nullptr) {
      throw Error(hmm +
                  ": pocketsphinx cannot load this acoustic model (package pocketsphinx-en-us)");
    }
    // The grammar's words are phones: "AH" is pronounced AH.
    size_t i = 0;
    for (const auto& p : phones) {
      ++i;
      if (ps_add_word(ps, p.c_str(), p.c_str(), i == phones.size()) < 0) {
        throw Error("pocketsphinx: the acoustic model has no phone " + p);
      }
    }
    if (ps_add_word(ps, kPause, kPauseModel, TRUE) < 0) {
      throw Error("pocketsphinx: the acoustic model has no silence phone");
    }
  }
  ~Decoder() {
    if (ps != nullptr) ps_free(ps);
  }

  std::vector<Segment> Collect() {
    std::vector<Segment> segs;
    for (ps_seg_t* s = ps_seg_iter(ps); s != nullptr; s = ps_seg_next(s)) {
      const char* word = ps_seg_word(s);
      if (word == nullptr || word[0] == '(') continue;  // "(NULL)": a null transition
      Segment seg;
      seg.label = word;
      ps_seg_frames(s, &seg.first_frame, &seg.last_frame);
      segs.push_back(std::move(seg));
    }
    return segs;
  }

  bool Run(const std::vector<int16_t>& pcm) {
    if (ps_start_utt(ps) < 0) return false;
    if (ps_process_raw(ps, pcm.data(), pcm.size(), FALSE, TRUE) < 0) return false;
    return ps_end_utt(ps) >= 0;
  }

  // Forced decode through the transcript. With `fixed` the path is a straight line (pronunciations
  // and pauses chosen); otherwise alternates and optional pauses are branches.
  std::vector<Segment> DecodeForced(const std::vector<int16_t>& pcm,
                                    const std::vector<std::vector<std::vector<std::string>>>& prons,
                                    const Path* fixed, bool optional_silence) {
    logmath_t* lmath = ps_get_logmath(ps);
    // Count states: a start state per word, a chain per pronunciation, pauses, final.
    int n_states = 1;
    for (size_t w = 0; w < prons.size(); ++w) {
      n_states += 2;  // pause-exit state and the word's end state
      const auto& alts =
          fixed ? std::vector<std::vector<std::string>>{fixed->phones_of_word[w]} : prons[w];
      for (const auto& alt : alts) n_states += static_cast<int>(alt.size());
    }
    n_states += 2;
    const std::string name = "align";  // replaces the previous utterance's grammar
    fsg_model_t* fsg = fsg_model_init(name.c_str(), lmath, 1.0f, n_states);
    const int pause_id = fsg_model_word_add(fsg, kPause);
    const int32 half = logmath_log(lmath, 0.5);
    const int32 one = 0;
    int next_state = 1;
    int cur = 0;  // the state before the pause slot of the next word
    auto pause_slot = [&](size_t slot) {
      const int after = next_state++;
      if (fixed) {
        if (fixed->pause_before[slot]) {
          fsg_model_trans_add(fsg, cur, after, one, pause_id);
        } else {
          fsg_model_null_trans_add(fsg, cur, after, one);
        }
      } else if (optional_silence) {
        fsg_model_trans_add(fsg, cur, after, half, pause_id);
        fsg_model_null_trans_add(fsg, cur, after, half);
      } else {
        fsg_model_null_trans_add(fsg, cur, after, one);
      }
      cur = after;
    };
    for (size_t w = 0; w < prons.size(); ++w) {
      pause_slot(w);
      const int word_end = next_state++;
      const auto& alts =
          fixed ? std::vector<std::vector<std::string>>{fixed->phones_of_word[w]} : prons[w];
      const int32 alt_logp = logmath_log(lmath, 1.0 / static_cast<double>(alts.size()));
      for (const auto& alt : alts) {
        int from = cur;
        for (size_t k = 0; k < alt.size(); ++k) {
          const int to = k + 1 == alt.size() ? word_end : next_state++;
          const int id = fsg_model_word_add(fsg, alt[k].c_str());
          fsg_model_trans_add(fsg, from, to, k == 0 ? alt_logp : one, id);
          from = to;
        }
      }
      cur = word_end;
    }
    pause_slot(prons.size());
    fsg->start_state = 0;
    fsg->final_state = cur;
    if (ps_set_fsg(ps, name.c_str(), fsg) < 0 || ps_set_search(ps, name.c_str()) < 0) {
      fsg_model_free(fsg);
      throw Error("pocketsphinx: cannot use the alignment grammar");
    }
    fsg_model_free(fsg);  // the search keeps its own reference
    if (!Run(pcm)) throw Error("pocketsphinx: decoding failed");
    return Collect();
  }

  // A free loop over every phone and the pause: the best any phone sequence scores.
  std::vector<Segment> DecodeFree(const std::vector<int16_t>& pcm,
                                  const std::set<std::string>& phones) {
    if (!phone_loop_loaded) {
      logmath_t* lmath = ps_get_logmath(ps);
      fsg_model_t* fsg = fsg_model_init("phones", lmath, 1.0f, 2);
      const int32 logp = logmath_log(lmath, 1.0 / static_cast<double>(phones.size() + 1));
      for (const auto& p : phones) {
        fsg_model_trans_add(fsg, 0, 0, logp, fsg_model_word_add(fsg, p.c_str()));
      }
      fsg_model_trans_add(fsg, 0, 0, logp, fsg_model_word_add(fsg, kPause));
      fsg_model_null_trans_add(fsg, 0, 1, 0);
      fsg->start_state = 0;
      fsg->final_state = 1;
      const int ok = ps_set_fsg(ps, "phones", fsg);
      fsg_model_free(fsg);
      if (ok < 0) throw Error("pocketsphinx: cannot build the free phone loop");
      phone_loop_loaded = true;
    }
    if (ps_set_search(ps, "phones") < 0) throw Error("pocketsphinx: no phone loop search");
    if (!Run(pcm)) throw Error("pocketsphinx: decoding failed");
    return Collect();
  }
};

Aligner::Aligner(Lexicon lexicon, AlignOptions options)
    : lexicon_(std::move(lexicon)), options_(std::move(options)) {
  for (const char* f : {"mdef", "means", "variances", "transition_matrices", "feat.params"}) {
    if (!std::filesystem::exists(options_.model_dir / f)) {
      throw Error((options_.model_dir / f).string() +
                  ": missing acoustic model file (Debian package pocketsphinx-en-us)");
    }
  }
  if (options_.grid_passes < 1 || options_.grid_passes > 16) {
    throw UsageError("grid passes: expected 1..16, found " + std::to_string(options_.grid_passes));
  }
  if (!options_.corrections.empty()) corrections_ = BoundaryCorrections::Read(options_.corrections);
  phones_ = {"AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D", "DH", "EH", "ER", "EY",
             "F",  "G",  "HH", "IH", "IY", "JH", "K",  "L",  "M", "N",  "NG", "OW", "OY",
             "P",  "R",  "S",  "SH", "T",  "TH", "UH", "UW", "V", "W",  "Y",  "Z",  "ZH"};
  const int n = std::max(1, options_.threads);
  for (int i = 0; i < n; ++i) decoders_.push_back(std::make_unique<Decoder>(options_, phones_));
  if (options_.confidence) {
    free_decoder_ = std::make_unique<Decoder>(
        options_, phones_,
        // The loop only normalizes scores: every fourth frame evaluated, narrower beams.
        std::vector<std::string>{"-ds", "4", "-beam", "1e-20", "-pbeam", "1e-20", "-wbeam",
                                 "1e-15"});
  }
}

Aligner::~Aligner() = default;

namespace {

// One phone or pause of the chosen path, with the word it belongs to (-1: a pause).
struct Unit {
  std::string label;
  int word = -1;
};

// Throws unless the audio can hold the transcript's shortest reading: three frames a phone.
void CheckAudioHoldsTranscript(const std::vector<std::vector<Pronunciation>>& prons,
                               size_t n_samples, int frame_rate, double duration_s) {
  size_t min_phones = 0;
  for (const auto& alts : prons) {
    size_t shortest = alts.front().size();
    for (const auto& a : alts) shortest = std::min(shortest, a.size());
    min_phones += shortest;
  }
  const size_t frames = n_samples * frame_rate / kRate;
  if (n_samples == 0) throw Error("audio: expected speech, found no samples");
  if (frames < min_phones * kMinFramesPerPhone) {
    throw Error("audio: " + FormatFixed(duration_s, 3) + " s cannot hold the " +
                std::to_string(min_phones) + " phones of the transcript (at least " +
                FormatFixed(static_cast<double>(min_phones * kMinFramesPerPhone) / frame_rate, 2) +
                " s needed)");
  }
}

std::vector<int16_t> ToPcm16(const std::vector<float>& samples) {
  std::vector<int16_t> pcm(samples.size());
  for (size_t i = 0; i < pcm.size(); ++i) {
    const float v = std::clamp(samples[i], -1.0f, 1.0f);
    pcm[i] = static_cast<int16_t>(std::lrint(v * 32767.0f));
  }
  return pcm;
}

// Which pronunciation of each word the first pass took, and where it paused: the segments'
// phones are split into the words' pronunciations (pauses only fall between words).
Path PathOfFirstPass(const std::vector<Segment>& first,
                     const std::vector<std::vector<Pronunciation>>& prons) {
  const size_t n_words = prons.size();
  Path path;
  path.phones_of_word.resize(n_words);
  path.pause_before.assign(n_words + 1, false);
  std::vector<std::string> labels;
  std::vector<bool> pause_after(first.size() + 1, false);  // a pause before labels[i]
  for (const auto& s : first) {
    if (s.label == kPause) {
      pause_after[labels.size()] = true;
    } else {
      labels.push_back(s.label);
    }
  }
  // match(w, i): the alternative of word w that starts at label i and leads to a full match.
  std::map<std::pair<size_t, size_t>, int> memo;
  std::function<int(size_t, size_t)> match = [&](size_t w, size_t i) -> int {
    if (w == n_words) return i == labels.size() ? 0 : -1;
    if (auto it = memo.find({w, i}); it != memo.end()) return it->second;
    int found = -1;
    for (size_t a = 0; a < prons[w].size() && found < 0; ++a) {
      const auto& alt = prons[w][a];
      if (i + alt.size() > labels.size() ||
          !std::equal(alt.begin(), alt.end(), labels.begin() + i)) {
        continue;
      }
      bool pause_inside = false;  // a pause cannot split a word
      for (size_t k = 1; k < alt.size(); ++k) pause_inside |= pause_after[i + k];
      if (!pause_inside && match(w + 1, i + alt.size()) >= 0) found = static_cast<int>(a);
    }
    return memo[{w, i}] = found;
  };
  size_t i = 0;
  for (size_t w = 0; w < n_words; ++w) {
    const int a = match(w, i);
    if (a < 0) throw Error("alignment: the decoder's path does not follow the transcript");
    path.pause_before[w] = pause_after[i];
    path.phones_of_word[w] = prons[w][a];
    i += prons[w][a].size();
  }
  path.pause_before[n_words] = pause_after[labels.size()];
  return path;
}

// The phones of the chosen path, in order, with the word each belongs to.
std::vector<Unit> UnitsOfPath(const Path& path) {
  const size_t n_words = path.phones_of_word.size();
  std::vector<Unit> units;
  for (size_t w = 0; w <= n_words; ++w) {
    if (path.pause_before[w]) units.push_back({kPause, -1});
    if (w < n_words) {
      for (const auto& p : path.phones_of_word[w]) units.push_back({p, static_cast<int>(w)});
    }
  }
  return units;
}

// Boundaries: the mean over the grids, less the learned corrections, kept ordered with at least
// one frame per unit.
std::vector<double> MeanBoundaries(const std::vector<std::vector<double>>& starts,
                                   const std::vector<Unit>& units,
                                   const std::optional<BoundaryCorrections>& corrections,
                                   double frame_s, double duration_s) {
  std::vector<double> start(units.size());
  for (size_t u = 0; u < units.size(); ++u) {
    double sum = 0;
    for (const auto& grid : starts) sum += grid[u];
    start[u] = sum / static_cast<double>(starts.size());
  }
  if (corrections) {
    for (size_t u = 1; u < units.size(); ++u) {
      start[u] -= corrections->Offset(units[u - 1].label, units[u].label);
    }
  }
  start[0] = 0.0;
  for (size_t u = 1; u < units.size(); ++u) {
    start[u] = std::clamp(start[u], start[u - 1] + frame_s, duration_s);
  }
  return start;
}

// Confidence: how often the free phone loop, over the phone's frames, hears the same phone
// (1) or one of its broad class (0.5). pocketsphinx normalizes scores per frame by the best
// active state, so forced and free acoustic scores are not comparable; their labels are.
std::vector<double> Confidences(const std::vector<Segment>& first,
                                const std::vector<Segment>& free_segs,
                                const std::vector<Unit>& units, size_t frames) {
  std::vector<const std::string*> heard(frames + 1, nullptr);
  for (const auto& s : free_segs) {
    for (int f = std::max(0, s.first_frame);
         f <= s.last_frame && f < static_cast<int>(heard.size()); ++f) {
      heard[f] = &s.label;
    }
  }
  std::vector<double> conf(units.size(), 1.0);
  for (size_t u = 0; u < units.size(); ++u) {
    const auto& s = first[u];
    const std::string cls = ArpabetClass(units[u].label);
    double agree = 0;
    int n = 0;
    for (int f = std::max(0, s.first_frame);
         f <= s.last_frame && f < static_cast<int>(heard.size()); ++f, ++n) {
      if (heard[f] == nullptr) continue;
      if (*heard[f] == units[u].label) {
        agree += 1.0;
      } else if (cls == ArpabetClass(*heard[f])) {
        agree += 0.5;
      }
    }
    conf[u] = n ? agree / n : 0.0;
  }
  return conf;
}

// The phones and words of the result, each word's confidence the mean of its phones'.
void FillUnits(const std::vector<Unit>& units, const std::vector<double>& start,
               const std::vector<double>& conf, const std::vector<std::string>& words,
               Alignment& result) {
  double conf_sum = 0;
  int conf_n = 0;
  for (size_t u = 0; u < units.size(); ++u) {
    AlignedUnit a;
    a.start_s = start[u];
    a.end_s = u + 1 < units.size() ? start[u + 1] : result.duration_s;
    a.label = units[u].label;
    a.word_index = units[u].word;
    a.confidence = conf[u];
    if (a.word_index >= 0) {
      conf_sum += a.confidence;
      ++conf_n;
      auto& wl = result.words;
      if (wl.empty() || wl.back().word_index != a.word_index) {
        wl.push_back({a.start_s, a.end_s, words[a.word_index], 0.0, a.word_index});
      }
      wl.back().end_s = a.end_s;
      wl.back().confidence += a.confidence;
    }
    result.phones.push_back(std::move(a));
  }
  for (auto& w : result.words) {
    int n = 0;
    for (const auto& p : result.phones) n += p.word_index == w.word_index;
    w.confidence /= std::max(1, n);
  }
  result.mean_confidence = conf_n ? conf_sum / conf_n : 0.0;
}

}  // namespace

// Pronunciations: the dictionary, then Festival's rules for the rest (added to the lexicon).
std::vector<std::vector<Pronunciation>> Aligner::Pronounce(const std::vector<std::string>& words,
                                                           Alignment& result) {
  std::vector<std::vector<Pronunciation>> prons(words.size());
  std::vector<std::string> missing;
  for (size_t i = 0; i < words.size(); ++i) {
    prons[i] = lexicon_.Find(words[i]);
    if (prons[i].empty() && std::find(missing.begin(), missing.end(), words[i]) == missing.end()) {
      missing.push_back(words[i]);
    }
  }
  if (missing.empty()) return prons;
  if (!options_.letter_to_sound) {
    throw Error("transcript: the dictionary has no pronunciation for \"" + missing.front() +
                "\" (letter-to-sound is off)");
  }
  const auto lts = FestivalPronunciations(missing);
  for (size_t i = 0; i < words.size(); ++i) {
    if (prons[i].empty()) prons[i] = {lts.at(words[i])};
  }
  result.letter_to_sound_words = missing;
  for (const auto& [w, p] : lts) lexicon_.Add(w, p);
  return prons;
}

// Pass 1 on the model's own grid, choosing pronunciations and pauses; when the beams prune every
// path (a long pause, noise, an unusual voice), again with wider beams (*wide set).
std::vector<Segment> Aligner::FirstPass(const std::vector<int16_t>& pcm,
                                        const std::vector<std::vector<Pronunciation>>& prons,
                                        bool* wide, Alignment& result) {
  *wide = false;
  std::vector<Segment> first =
      decoders_[0]->DecodeForced(pcm, prons, nullptr, options_.optional_silence);
  if (!first.empty()) return first;
  if (!wide_decoder_) {
    wide_decoder_ = std::make_unique<Decoder>(
        options_, phones_,
        std::vector<std::string>{"-beam", "1e-100", "-pbeam", "1e-100", "-wbeam", "1e-80"});
  }
  first = wide_decoder_->DecodeForced(pcm, prons, nullptr, options_.optional_silence);
  if (!first.empty()) result.warnings.push_back("aligned only with widened search beams");
  *wide = true;
  return first;
}

// The further grids: the audio delayed by p / passes of a frame, decoded on the fixed path.
// starts[p][u]: unit u's start on grid p (grid 0 is the first pass). A grid that fails keeps the
// first pass's starts and its error is returned.
std::string Aligner::RefineOnGrids(const std::vector<int16_t>& pcm,
                                   const std::vector<std::vector<Pronunciation>>& prons,
                                   const Path& path, bool wide,
                                   std::vector<std::vector<double>>& starts) {
  const int passes = static_cast<int>(starts.size());
  const size_t n_units = starts[0].size();
  const int frame_step = kRate / options_.frame_rate;
  const double frame_s = 1.0 / options_.frame_rate;
  const double boundary_offset_s = kWindowS / 2 - frame_s / 2;
  auto shifted = [&](int p) {
    const int delay = p * frame_step / passes;
    std::vector<int16_t> out(delay + pcm.size());
    for (int i = 0; i < delay; ++i) out[i] = pcm[std::min<size_t>(delay - i, pcm.size() - 1)];
    std::copy(pcm.begin(), pcm.end(), out.begin() + delay);
    return out;
  };
  std::mutex error_mutex;
  std::string error;
  auto run_pass = [&](Decoder& dec, int p) {
    try {
      const int delay = p * frame_step / passes;
      auto segs = dec.DecodeForced(shifted(p), prons, &path, false);
      if (segs.size() != n_units) throw Error("a shifted grid lost the path");
      for (size_t u = 0; u < n_units; ++u) {
        starts[p][u] =
            segs[u].first_frame * frame_s + boundary_offset_s - static_cast<double>(delay) / kRate;
      }
    } catch (const std::exception& e) {
      std::lock_guard lock(error_mutex);
      error = e.what();
      for (size_t u = 0; u < n_units; ++u) starts[p][u] = starts[0][u];
    }
  };
  // The grid passes share the forced decoders (or use the wide one, as the first pass did).
  if (wide) {
    for (int p = 1; p < passes; ++p) run_pass(*wide_decoder_, p);
    return error;
  }
  std::atomic<int> next_pass{1};
  auto worker = [&](Decoder& dec) {
    for (int p = next_pass++; p < passes; p = next_pass++) run_pass(dec, p);
  };
  std::vector<std::future<void>> workers;
  for (size_t d = 1; d < decoders_.size(); ++d) {
    workers.push_back(std::async(std::launch::async, worker, std::ref(*decoders_[d])));
  }
  worker(*decoders_[0]);
  for (auto& w : workers) w.get();
  return error;
}

Alignment Aligner::Align(const std::vector<float>& samples_16k,
                         const std::vector<std::string>& words) {
  Alignment result;
  result.duration_s = static_cast<double>(samples_16k.size()) / kRate;
  if (words.empty()) throw Error("transcript: expected at least one word, found none");
  const auto prons = Pronounce(words, result);
  CheckAudioHoldsTranscript(prons, samples_16k.size(), options_.frame_rate, result.duration_s);
  const size_t frames = samples_16k.size() * options_.frame_rate / kRate;
  const double frame_s = 1.0 / options_.frame_rate;
  // The window of frame t is centred at t * step + half the window: a boundary between frames
  // t-1 and t sits midway between their centres.
  const double boundary_offset_s = kWindowS / 2 - frame_s / 2;
  const std::vector<int16_t> pcm = ToPcm16(samples_16k);

  // The free phone loop for the confidences runs beside the forced passes.
  std::future<std::vector<Segment>> free_pass;
  if (free_decoder_) {
    free_pass =
        std::async(std::launch::async, [&] { return free_decoder_->DecodeFree(pcm, phones_); });
  }
  bool wide = false;
  const std::vector<Segment> first = FirstPass(pcm, prons, &wide, result);
  if (first.empty()) {
    if (free_pass.valid()) free_pass.wait();
    throw Error(
        "alignment: the decoder found no path through the transcript in this audio (does the "
        "transcript match the speech?)");
  }
  const Path path = PathOfFirstPass(first, prons);
  const std::vector<Unit> units = UnitsOfPath(path);
  if (units.size() != first.size()) throw Error("alignment: inconsistent decoder path");

  // Further grids on the fixed path; each boundary is the mean over the grids.
  std::vector<std::vector<double>> starts(options_.grid_passes, std::vector<double>(units.size()));
  for (size_t u = 0; u < units.size(); ++u) {
    starts[0][u] = first[u].first_frame * frame_s + boundary_offset_s;
  }
  const std::string grid_error = RefineOnGrids(pcm, prons, path, wide, starts);
  std::vector<Segment> free_segs;
  if (free_pass.valid()) free_segs = free_pass.get();
  if (!grid_error.empty()) result.warnings.push_back("boundary refinement: " + grid_error);

  const std::vector<double> start =
      MeanBoundaries(starts, units, corrections_, frame_s, result.duration_s);
  const std::vector<double> conf = free_decoder_ ? Confidences(first, free_segs, units, frames)
                                                 : std::vector<double>(units.size(), 1.0);
  FillUnits(units, start, conf, words, result);
  result.low_confidence = options_.confidence && result.mean_confidence < options_.low_confidence;
  if (result.low_confidence) {
    result.warnings.push_back("low confidence (" + FormatFixed(result.mean_confidence, 2) +
                              "): does the transcript match the audio?");
  }
  return result;
}

std::string AlignmentJson(const Alignment& a, const std::string& audio_name,
                          const std::vector<std::string>& words) {
  nlohmann::ordered_json j;
  j["format"] = "facemo-alignment";
  j["version"] = 1;
  j["audio"] = audio_name;
  j["transcript"] = words;
  j["duration_s"] = a.duration_s;
  j["mean_confidence"] = a.mean_confidence;
  j["low_confidence"] = a.low_confidence;
  j["letter_to_sound"] = a.letter_to_sound_words;
  j["warnings"] = a.warnings;
  auto units = [](const std::vector<AlignedUnit>& v) {
    nlohmann::ordered_json out = nlohmann::ordered_json::array();
    for (const auto& u : v) {
      out.push_back({{"start_s", u.start_s},
                     {"end_s", u.end_s},
                     {"label", u.label},
                     {"confidence", u.confidence},
                     {"word", u.word_index}});
    }
    return out;
  };
  j["words"] = units(a.words);
  j["phones"] = units(a.phones);
  return j.dump(1) + "\n";
}

}  // namespace facemo::preprocess
