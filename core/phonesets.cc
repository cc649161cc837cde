#include "core/phonesets.h"

#include <map>

namespace facemo {
namespace {

const std::map<std::string, std::string>& Table(PhoneSet s) {
  // Festival's radio set: ARPAbet in lower case plus reduced and syllabic variants.
  static const std::map<std::string, std::string> festival = {
      {"pau", "sil"}, {"h#", "sil"}, {"brth", "sil"}, {"ax", "AH"}, {"axr", "ER"}, {"dx", "D"},
      {"el", "L"},    {"em", "M"},   {"en", "N"},     {"nx", "N"},  {"hv", "HH"}};
  // TIMIT's 61 phones folded to 39 (Lee & Hon 1989): closures, pauses and glottal stops to silence.
  static const std::map<std::string, std::string> timit = {
      {"h#", "sil"},  {"pau", "sil"}, {"epi", "sil"}, {"bcl", "sil"}, {"dcl", "sil"},
      {"gcl", "sil"}, {"pcl", "sil"}, {"tcl", "sil"}, {"kcl", "sil"}, {"q", "sil"},
      {"ax", "AH"},   {"ax-h", "AH"}, {"axr", "ER"},  {"dx", "D"},    {"el", "L"},
      {"em", "M"},    {"en", "N"},    {"eng", "NG"},  {"nx", "N"},    {"hv", "HH"},
      {"ix", "IH"},   {"ux", "UW"}};
  // SAMPA for English (Wells).
  static const std::map<std::string, std::string> sampa = {
      {"p", "P"},    {"b", "B"},   {"t", "T"},   {"d", "D"},   {"k", "K"},   {"g", "G"},
      {"m", "M"},    {"n", "N"},   {"N", "NG"},  {"r", "R"},   {"r\\", "R"}, {"f", "F"},
      {"v", "V"},    {"T", "TH"},  {"D", "DH"},  {"s", "S"},   {"z", "Z"},   {"S", "SH"},
      {"Z", "ZH"},   {"h", "HH"},  {"tS", "CH"}, {"dZ", "JH"}, {"l", "L"},   {"j", "Y"},
      {"w", "W"},    {"I", "IH"},  {"e", "EH"},  {"E", "EH"},  {"{", "AE"},  {"V", "AH"},
      {"Q", "AA"},   {"U", "UH"},  {"@", "AH"},  {"i:", "IY"}, {"u:", "UW"}, {"3:", "ER"},
      {"A:", "AA"},  {"O:", "AO"}, {"eI", "EY"}, {"aI", "AY"}, {"OI", "OY"}, {"@U", "OW"},
      {"aU", "AW"},  {"I@", "IH"}, {"e@", "EH"}, {"U@", "UH"}, {"i", "IY"},  {"u", "UW"},
      {"sil", "sil"}};
  // MOCHA-TIMIT's labels (a BEEP/Unisyn-style set in lower case).
  static const std::map<std::string, std::string> mocha = {
      {"sil", "sil"}, {"breath", "sil"}, {"a", "AE"},  {"aa", "AA"}, {"ai", "AY"}, {"au", "AW"},
      {"e", "EH"},    {"ei", "EY"},      {"i", "IH"},  {"ii", "IY"}, {"iy", "IY"}, {"o", "AA"},
      {"oo", "AO"},   {"oi", "OY"},      {"ou", "OW"}, {"u", "UH"},  {"uu", "UW"}, {"uh", "AH"},
      {"@", "AH"},    {"@@", "ER"},      {"i@", "IH"}, {"e@", "EH"}, {"u@", "UH"}, {"h", "HH"},
      {"ch", "CH"},   {"jh", "JH"},      {"sh", "SH"}, {"zh", "ZH"}, {"th", "TH"}, {"dh", "DH"},
      {"ng", "NG"},   {"y", "Y"},        {"w", "W"},   {"r", "R"},   {"l", "L"},   {"p", "P"},
      {"b", "B"},     {"t", "T"},        {"d", "D"},   {"k", "K"},   {"g", "G"},   {"f", "F"},
      {"v", "V"},     {"s", "S"},        {"z", "Z"},   {"m", "M"},   {"n", "N"}};
  static const std::map<std::string, std::string> none;
  switch (s) {
    case PhoneSet::kFestivalRadio:
      return festival;
    case PhoneSet::kTimit:
      return timit;
    case PhoneSet::kSampa:
      return sampa;
    case PhoneSet::kMocha:
      return mocha;
    case PhoneSet::kArpabet:
      return none;
  }
  return none;
}

std::optional<std::string> NormalizeArpabet(std::string p) {
  static const char* const arpabet[] = {"AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D",  "DH",
                                        "EH", "ER", "EY", "F",  "G",  "HH", "IH", "IY", "JH", "K",
                                        "L",  "M",  "N",  "NG", "OW", "OY", "P",  "R",  "S",  "SH",
                                        "T",  "TH", "UH", "UW", "V",  "W",  "Y",  "Z",  "ZH"};
  while (!p.empty() && std::isdigit(static_cast<unsigned char>(p.back()))) p.pop_back();
  for (char& c : p) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (IsPauseLabel(p)) return std::string("sil");
  for (const char* a : arpabet) {
    if (p == a) return p;
  }
  return std::nullopt;
}

}  // namespace

const char* PhoneSetName(PhoneSet s) {
  switch (s) {
    case PhoneSet::kArpabet:
      return "arpabet";
    case PhoneSet::kFestivalRadio:
      return "festival";
    case PhoneSet::kTimit:
      return "timit";
    case PhoneSet::kSampa:
      return "sampa";
    case PhoneSet::kMocha:
      return "mocha";
  }
  return "?";
}

namespace {
constexpr PhoneSet kPhoneSets[] = {PhoneSet::kArpabet, PhoneSet::kFestivalRadio, PhoneSet::kTimit,
                                   PhoneSet::kSampa, PhoneSet::kMocha};
}

std::vector<std::string> PhoneSetNames() {
  std::vector<std::string> out;
  for (PhoneSet s : kPhoneSets) out.push_back(PhoneSetName(s));
  return out;
}

std::optional<PhoneSet> PhoneSetFromName(const std::string& name) {
  for (PhoneSet s : kPhoneSets) {
    if (name == PhoneSetName(s)) return s;
  }
  return std::nullopt;
}

bool IsPauseLabel(const std::string& label) {
  std::string l = label;
  for (char& c : l) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  static const char* const kPauses[] = {"",      "sil", "sil0",   "sp",   "pau",   "#", "h#",
                                        "<sil>", "spn", "breath", "brth", "noise", "_"};
  for (const char* p : kPauses)
    if (l == p) return true;
  return false;
}

std::optional<std::string> ToArpabet(PhoneSet s, const std::string& phone) {
  const auto& table = Table(s);
  if (auto it = table.find(phone); it != table.end()) return it->second;
  if (s == PhoneSet::kSampa || s == PhoneSet::kMocha) return std::nullopt;  // case matters in SAMPA
  return NormalizeArpabet(phone);  // ARPAbet, and the sets that extend it (Festival, TIMIT)
}

const char* ArpabetClass(const std::string& phone) {
  static const std::map<std::string, const char*> classes = [] {
    std::map<std::string, const char*> m;
    for (const char* v : {"AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW",
                          "OY", "UH", "UW"}) {
      m[v] = "vowel";
    }
    for (const char* c : {"P", "B", "T", "D", "K", "G"}) m[c] = "stop";
    for (const char* c : {"F", "V", "TH", "DH", "S", "Z", "SH", "ZH", "HH"}) m[c] = "fricative";
    for (const char* c : {"CH", "JH"}) m[c] = "affricate";
    for (const char* c : {"M", "N", "NG"}) m[c] = "nasal";
    for (const char* c : {"L", "R", "W", "Y"}) m[c] = "approximant";
    m["sil"] = "pause";
    return m;
  }();
  auto it = classes.find(phone);
  return it == classes.end() ? "other" : it->second;
}

}  // namespace facemo
