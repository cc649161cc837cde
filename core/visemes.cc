#include "core/visemes.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace facemo {
namespace {

constexpr const char* kDefault =
    R"(# facemo default phoneme-to-viseme table: 13 classes of ARPAbet phones.
sil: sil sp pau SIL
bilabial: P B M
labiodental: F V
dental: TH DH
alveolar: T D N L
velar: K G NG HH
postalveolar: CH JH SH ZH
sibilant: S Z
rhotic: R ER
rounded: W UW UH OW OY
open: AA AO AW AH
mid: AE EH EY AY
spread: IY IH Y
)";

VisemeTable Parse(std::istream& in, const std::string& source) {
  VisemeTable t;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) {
      ThrowFieldError(source, "line " + std::to_string(line_no), "'CLASS: PHONE PHONE ...'",
                      "'" + line.substr(0, 40) + "'");
    }
    std::istringstream name_in(line.substr(0, colon)), phones(line.substr(colon + 1));
    std::string name;
    name_in >> name;
    if (name.empty())
      ThrowFieldError(source, "line " + std::to_string(line_no), "a class name before ':'", "none");
    t.classes.push_back(name);
    for (std::string p; phones >> p;) {
      if (t.class_of_phone.count(p)) {
        ThrowFieldError(source, "line " + std::to_string(line_no), "each phone in one class",
                        p + " already in " + t.class_of_phone[p]);
      }
      t.class_of_phone[p] = name;
    }
  }
  if (t.classes.empty()) throw Error(source + ": expected at least one viseme class");
  return t;
}

}  // namespace

std::string VisemeTable::ClassOf(const std::string& phone) const {
  auto it = class_of_phone.find(phone);
  if (it != class_of_phone.end()) return it->second;
  std::string base = phone;
  while (!base.empty() && std::isdigit(static_cast<unsigned char>(base.back()))) base.pop_back();
  for (char& c : base) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  it = class_of_phone.find(base);
  if (it != class_of_phone.end()) return it->second;
  it = class_of_phone.find(phone == "SIL" ? "sil" : base == "SP" ? "sp" : "");
  return it != class_of_phone.end() ? it->second : "";
}

VisemeTable DefaultVisemeTable() {
  std::istringstream in(kDefault);
  return Parse(in, "default viseme table");
}

std::string FormatVisemeTable(const VisemeTable& t) {
  std::string s = "# phoneme-to-viseme table: CLASS: PHONE PHONE ...\n";
  for (const auto& c : t.classes) {
    s += c + ":";
    for (const auto& [p, cls] : t.class_of_phone) {
      if (cls == c) s += " " + p;
    }
    s += "\n";
  }
  return s;
}

VisemeTable ReadVisemeTable(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  return Parse(in, path.string());
}

VisemeTable ParseVisemeTable(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  return Parse(in, source);
}

}  // namespace facemo
