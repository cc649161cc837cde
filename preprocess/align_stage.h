// facemo-align as typed calls (docs/align.md): aligning an audio file, a take or a session with
// its transcript (RunAlign), comparing alignments with reference labels (RunAlignEvaluation), and
// the transcript's pronunciations (Pronounce). The executable only parses flags and prints.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/progress.h"
#include "core/textgrid.h"
#include "preprocess/align.h"
#include "preprocess/align_eval.h"
#include "preprocess/lexicon.h"

namespace facemo::preprocess {

struct AlignStageOptions {
  // Exactly one of audio, take and session.
  std::filesystem::path audio;    // any format FFmpeg reads
  std::filesystem::path take;     // a take folder (transcript: its take.json sentence)
  std::filesystem::path session;  // every take folder of a session (each its own sentence)
  // Output: for audio OUT.TextGrid and OUT.json (OUT may end in .TextGrid); for a take the derived
  // take folder; for a session the folder of derived takes.
  std::filesystem::path out;
  std::string text;                  // the transcript (audio; a take's override)
  std::filesystem::path transcript;  // or a text file holding it
  std::filesystem::path dictionary;  // CMU format; empty: Lexicon::DefaultPath()
  std::string corrections = "none";  // a table, "festival" (the shipped one) or "none"
  AlignOptions aligner;
  // Throws UsageError naming the option and what was expected.
  void Check() const;
};

struct AlignSummary {
  std::vector<std::filesystem::path> outputs;  // the TextGrid, or the take folders written
  std::string alignment_json;                  // audio: what OUT.json holds
  bool low_confidence = false;                 // some alignment is flagged (AlignOptions)
};

// Aligns and writes as the options say; warnings and counts go to the log. Throws facemo::Error
// naming the file and what is wrong; nothing existing is overwritten.
AlignSummary RunAlign(const AlignStageOptions& options, Progress& progress);

// Aligns a take folder into a derived take with phones.lab, words.lab, alignment.TextGrid and
// alignment.json attached (transcript: `text`, else the take's sentence). Returns whether the
// alignment has low confidence.
bool AlignTake(Aligner& aligner, const std::filesystem::path& in, const std::filesystem::path& out,
               const std::string& text);

// The alignment as a TextGrid of two tiers, words (gaps as empty intervals) and phones.
TextGrid ToTextGrid(const Alignment& a);

struct AlignEvalOptions {
  std::filesystem::path reference, hypothesis;  // two label files, or two folders paired by stem
  std::string reference_tier = "phones", hypothesis_tier = "phones";
  std::string reference_format = "auto", hypothesis_format = "auto";  // LabelFormatFromName
  std::string reference_phoneset = "arpabet", hypothesis_phoneset = "arpabet";
  std::filesystem::path plot;               // a histogram of the boundary errors (.png, .svg)
  std::filesystem::path train_corrections;  // learn a corrections table from the errors here
  void Check() const;
};

// Boundary errors of every pair of files, pooled; writes the plot and the corrections table when
// asked.
BoundaryEvaluation RunAlignEvaluation(const AlignEvalOptions& options);

// The words of `text` with their first pronunciation: the dictionary's, else Festival's
// letter-to-sound (an error when `letter_to_sound` is false and a word is missing).
std::vector<std::pair<std::string, Pronunciation>> Pronounce(
    const std::string& text, const std::filesystem::path& dictionary, bool letter_to_sound);

// The text of a transcript file. Throws facemo::Error naming it.
std::string ReadTranscript(const std::filesystem::path& path);

}  // namespace facemo::preprocess
