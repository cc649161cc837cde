// Pronunciations for forced alignment: the CMU pronouncing dictionary as pocketsphinx ships it
// (`word P H O N E S`, alternates as `word(2)`), transcript normalization, and Festival's
// letter-to-sound rules for words the dictionary lacks. Phones are ARPAbet without stress.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace facemo::preprocess {

using Pronunciation = std::vector<std::string>;  // ARPAbet phones, upper case

class Lexicon {
 public:
  // Reads a CMU-style dictionary (one pronunciation a line, "#" comments). The file is indexed,
  // not parsed: a line's phones are checked when its word is looked up, and a bad entry then
  // throws facemo::Error naming the file and the line.
  static Lexicon Read(const std::filesystem::path& path);
  // The same from the dictionary's text; `path` names it in messages.
  static Lexicon Parse(std::string text, const std::filesystem::path& path);
  // pocketsphinx's en-us dictionary (/usr/share/pocketsphinx/model/en-us/cmudict-en-us.dict).
  static std::filesystem::path DefaultPath();

  void Add(const std::string& word, Pronunciation phones);
  // All pronunciations of `word` (lower case); empty if the word is unknown.
  std::vector<Pronunciation> Find(const std::string& word) const;
  size_t size() const { return entries_.size() + added_.size(); }

 private:
  struct Entry {
    std::string_view word;    // lower case, "(2)" removed
    std::string_view phones;  // the rest of the line
    uint32_t line = 0;
  };
  std::filesystem::path source_;
  std::shared_ptr<const std::string> text_;  // the entries point into it
  std::vector<Entry> entries_;               // sorted by word, file order within a word
  std::unordered_map<std::string, std::vector<Pronunciation>> added_;
};

// Splits a transcript into lower-case words: letters and apostrophes inside words are kept,
// hyphens and other punctuation separate words. Throws facemo::Error for digits (spell
// numbers out: their reading is ambiguous) and for a transcript without words.
std::vector<std::string> TranscriptWords(const std::string& text);

// Festival's letter-to-sound (its CMU lexicon and rules, `lex.lookup`) for each word; throws
// facemo::Error if Festival is missing or answers something unreadable.
std::map<std::string, Pronunciation> FestivalPronunciations(const std::vector<std::string>& words);

}  // namespace facemo::preprocess
