// Forced phone alignment with pocketsphinx (en-us acoustic model): a transcript's words, their
// pronunciations (CMU dictionary, Festival letter-to-sound for the rest) and optional pauses become
// a finite-state grammar whose "words" are phones, and the decoder's best path through it gives
// phone and word times. Boundaries can be refined by decoding the audio again on frame grids
// shifted by a fraction of the 10 ms frame step and averaging, and by learned boundary-specific
// corrections (docs/align.md); every phone gets a confidence from how often a free phone loop
// hears the same phone over its frames.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "preprocess/boundary_corrections.h"
#include "preprocess/lexicon.h"

namespace facemo::preprocess {

struct AlignOptions {
  std::filesystem::path model_dir = "/usr/share/pocketsphinx/model/en-us/en-us";
  int frame_rate = 100;          // frames per second (the model was trained at 100)
  int grid_passes = 1;           // frame grids (shifts of 10 ms / passes); 1 = plain pocketsphinx
  bool optional_silence = true;  // a pause may sit between words (and at both ends)
  bool letter_to_sound = true;   // Festival for words the dictionary lacks; else an error
  bool confidence = true;        // free phone-loop pass for per-phone confidences
  int threads = 2;               // decoders running in parallel
  double low_confidence = 0.3;   // mean phone confidence under which the result is flagged
  // Boundary-specific bias corrections (boundary_corrections.h); empty: none.
  std::filesystem::path corrections;
};

struct AlignedUnit {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string label;        // ARPAbet phone, "sil", or the word
  double confidence = 1.0;  // 0..1 (words: the mean of their phones)
  int word_index = -1;      // index into the transcript's words (-1 for pauses)
};

struct Alignment {
  std::vector<AlignedUnit> words;   // transcript words (no pauses)
  std::vector<AlignedUnit> phones;  // contiguous from 0 to duration_s, pauses as "sil"
  double duration_s = 0.0;
  double mean_confidence = 1.0;                    // over non-pause phones
  bool low_confidence = false;                     // mean_confidence < AlignOptions::low_confidence
  std::vector<std::string> letter_to_sound_words;  // pronounced by Festival's rules
  std::vector<std::string> warnings;
};

namespace align_detail {
struct Segment;  // one recognised unit of a decode (align.cc)
struct Path;     // the pronunciations and pauses the first pass chose (align.cc)
}  // namespace align_detail

class Aligner {
 public:
  // Loads the acoustic model once per decoder thread; throws facemo::Error naming a missing
  // model file. The lexicon is the user's dictionary (Lexicon::Read).
  Aligner(Lexicon lexicon, AlignOptions options);
  ~Aligner();
  Aligner(const Aligner&) = delete;
  Aligner& operator=(const Aligner&) = delete;

  // samples: mono at 16 kHz, full scale +-1. words: TranscriptWords(text). Throws facemo::Error
  // when the audio is empty or too short for the transcript, or the decoder finds no path.
  Alignment Align(const std::vector<float>& samples_16k, const std::vector<std::string>& words);

  const AlignOptions& options() const { return options_; }

 private:
  struct Decoder;
  using Segment = align_detail::Segment;
  using Path = align_detail::Path;
  // The phases of Align (align.cc).
  std::vector<std::vector<Pronunciation>> Pronounce(const std::vector<std::string>& words,
                                                    Alignment& result);
  std::vector<Segment> FirstPass(const std::vector<int16_t>& pcm,
                                 const std::vector<std::vector<Pronunciation>>& prons, bool* wide,
                                 Alignment& result);
  std::string RefineOnGrids(const std::vector<int16_t>& pcm,
                            const std::vector<std::vector<Pronunciation>>& prons, const Path& path,
                            bool wide, std::vector<std::vector<double>>& starts);

  Lexicon lexicon_;
  AlignOptions options_;
  std::optional<BoundaryCorrections> corrections_;
  std::set<std::string> phones_;                    // the model's phones, pauses excluded
  std::vector<std::unique_ptr<Decoder>> decoders_;  // forced alignment, one per thread
  std::unique_ptr<Decoder> free_decoder_;           // the free phone loop (confidences)
  std::unique_ptr<Decoder> wide_decoder_;           // wider beams, made when first needed
};

// JSON of an alignment ("facemo-alignment" version 1, docs/formats/alignment-json.md).
std::string AlignmentJson(const Alignment& a, const std::string& audio_name,
                          const std::vector<std::string>& words);

}  // namespace facemo::preprocess
