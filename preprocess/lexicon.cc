#include "preprocess/lexicon.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>
#include <string_view>
#include <unordered_set>

#include "core/error.h"
#include "core/phonesets.h"
#include "core/subprocess.h"

namespace facemo::preprocess {
namespace {

// The 39 ARPAbet phones of the CMU dictionary (and of pocketsphinx's en-us model).
const std::unordered_set<std::string>& CmuPhones() {
  static const std::unordered_set<std::string> phones = {
      "AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D", "DH", "EH", "ER", "EY",
      "F",  "G",  "HH", "IH", "IY", "JH", "K",  "L",  "M", "N",  "NG", "OW", "OY",
      "P",  "R",  "S",  "SH", "T",  "TH", "UH", "UW", "V", "W",  "Y",  "Z",  "ZH"};
  return phones;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

std::filesystem::path Lexicon::DefaultPath() {
  return "/usr/share/pocketsphinx/model/en-us/cmudict-en-us.dict";
}

Lexicon Lexicon::Read(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open the pronunciation dictionary");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return Parse(buffer.str(), path);
}

Lexicon Lexicon::Parse(std::string text_in, const std::filesystem::path& path) {
  auto text = std::make_shared<std::string>(std::move(text_in));
  Lexicon lex;
  lex.source_ = path;
  std::string& t = *text;
  lex.entries_.reserve(t.size() / 20);
  size_t pos = 0;
  uint32_t line_no = 0;
  while (pos < t.size()) {
    size_t eol = t.find('\n', pos);
    if (eol == std::string::npos) eol = t.size();
    ++line_no;
    size_t b = pos, e = eol;
    pos = eol + 1;
    if (e > b && t[e - 1] == '\r') --e;
    while (b < e && (t[b] == ' ' || t[b] == '\t')) ++b;
    if (b == e || t[b] == '#' || t.compare(b, 3, ";;;") == 0) continue;
    size_t word_end = b;
    while (word_end < e && t[word_end] != ' ' && t[word_end] != '\t') ++word_end;
    for (size_t i = b; i < word_end; ++i) {
      t[i] = static_cast<char>(std::tolower(static_cast<unsigned char>(t[i])));
    }
    std::string_view word(t.data() + b, word_end - b);
    // "word(2)" is the second pronunciation of "word".
    if (size_t paren = word.find('(');
        paren != std::string_view::npos && paren > 0 && word.back() == ')') {
      word = word.substr(0, paren);
    }
    lex.entries_.push_back({word, std::string_view(t.data() + word_end, e - word_end), line_no});
  }
  std::stable_sort(lex.entries_.begin(), lex.entries_.end(),
                   [](const Entry& x, const Entry& y) { return x.word < y.word; });
  lex.text_ = std::move(text);
  return lex;
}

void Lexicon::Add(const std::string& word, Pronunciation phones) {
  auto& prons = added_[word];
  for (const auto& p : prons) {
    if (p == phones) return;
  }
  prons.push_back(std::move(phones));
}

std::vector<Pronunciation> Lexicon::Find(const std::string& word) const {
  std::vector<Pronunciation> result;
  auto [lo, hi] = std::equal_range(entries_.begin(), entries_.end(), Entry{word, {}, 0},
                                   [](const Entry& x, const Entry& y) { return x.word < y.word; });
  for (auto it = lo; it != hi; ++it) {
    Pronunciation phones;
    std::istringstream fields{std::string(it->phones)};
    std::string phone;
    while (fields >> phone) {
      if (phone[0] == '#') break;  // trailing comment
      const std::string raw = phone;
      if (phone.back() >= '0' && phone.back() <= '2') phone.pop_back();  // stress
      for (char& c : phone) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      if (!CmuPhones().count(phone)) {
        ThrowFieldError(source_.string(), "line " + std::to_string(it->line),
                        "ARPAbet phones after the word", "'" + raw + "'");
      }
      phones.push_back(phone);
    }
    if (phones.empty()) {
      ThrowFieldError(source_.string(), "line " + std::to_string(it->line),
                      "a word followed by its phones", "only '" + std::string(it->word) + "'");
    }
    if (std::find(result.begin(), result.end(), phones) == result.end()) {
      result.push_back(std::move(phones));
    }
  }
  if (auto it = added_.find(word); it != added_.end()) {
    for (const auto& p : it->second) {
      if (std::find(result.begin(), result.end(), p) == result.end()) result.push_back(p);
    }
  }
  return result;
}

std::vector<std::string> TranscriptWords(const std::string& text) {
  std::vector<std::string> words;
  std::string word;
  auto flush = [&] {
    // Apostrophes only inside or at the end of a word ("don't", "james'"), not as quotes.
    while (!word.empty() && word.front() == '\'') word.erase(word.begin());
    if (!word.empty()) words.push_back(Lower(word));
    word.clear();
  };
  for (unsigned char c : text) {
    if (std::isdigit(c)) {
      throw Error("transcript: expected words, found a digit in \"" + text +
                  "\" (spell numbers out: \"twelve\", \"nineteen ninety\")");
    }
    if (std::isalpha(c) || (c == '\'' && !word.empty()) || c >= 0x80) {
      word.push_back(static_cast<char>(c));
    } else {
      flush();
    }
  }
  flush();
  if (words.empty()) throw Error("transcript: expected at least one word, found none");
  return words;
}

std::map<std::string, Pronunciation> FestivalPronunciations(const std::vector<std::string>& words) {
  std::map<std::string, Pronunciation> result;
  if (words.empty()) return result;
  if (!ProgramAvailable("festival")) {
    throw Error("letter-to-sound: festival is not installed (Debian package festival)");
  }
  std::string script = "(voice_kal_diphone)\n";
  for (const auto& w : words) {
    for (char c : w) {
      if (c == '"' || c == '\\') throw Error("letter-to-sound: cannot look up \"" + w + "\"");
    }
    script += "(print (lex.lookup \"" + w + "\" nil))\n";
  }
  const std::string out = RunProcessChecked({"festival", "--pipe"}, script);
  // Each answer: ("word" nil (((p h o n) 1) ((n e s) 0))): phones inside the syllable lists.
  std::istringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.size() < 3 || line[0] != '(' || line[1] != '"') continue;
    const size_t close_quote = line.find('"', 2);
    if (close_quote == std::string::npos) continue;
    const std::string word = line.substr(2, close_quote - 2);
    Pronunciation phones;
    std::string token;
    int depth = 1;  // inside the answer's opening parenthesis
    for (size_t i = close_quote + 1; i <= line.size(); ++i) {
      const char c = i < line.size() ? line[i] : ' ';
      if (c == '(' || c == ')' || c == ' ') {
        // Phones sit at depth 4: (word nil ((( phones ) stress) ...)).
        if (!token.empty() && depth == 4) {
          auto arpabet = ToArpabet(PhoneSet::kFestivalRadio, token);
          if (!arpabet || !CmuPhones().count(*arpabet)) {
            throw Error("letter-to-sound: Festival gave \"" + word + "\" the unknown phone '" +
                        token + "'");
          }
          phones.push_back(*arpabet);
        }
        token.clear();
        if (c == '(') ++depth;
        if (c == ')') --depth;
      } else {
        token.push_back(c);
      }
    }
    if (!phones.empty()) result[word] = std::move(phones);
  }
  for (const auto& w : words) {
    if (!result.count(w)) {
      throw Error("letter-to-sound: Festival gave no pronunciation for \"" + w + "\"");
    }
  }
  return result;
}

}  // namespace facemo::preprocess
