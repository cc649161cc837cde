// Phoneme-to-viseme table (docs/formats/visemes.md): 13 classes of visually similar ARPAbet
// phones, after MPEG-4's viseme groups, adapted to English (paper Sec. VI-A uses 13 key shapes).
// Editable: a text file of lines "CLASS: PHONE PHONE ...", '#' comments.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace facemo {

struct VisemeTable {
  std::vector<std::string> classes;                   // in file order
  std::map<std::string, std::string> class_of_phone;  // ARPAbet (no stress digits) -> class

  // The class of a phone; stress digits are ignored ("AH0" -> "AH"); "" if unknown.
  std::string ClassOf(const std::string& phone) const;
};

VisemeTable DefaultVisemeTable();
std::string FormatVisemeTable(const VisemeTable& table);
// Throws facemo::Error naming the file, the line and what was expected.
VisemeTable ReadVisemeTable(const std::filesystem::path& path);
// The same from text held elsewhere (a model file); `source` names it in errors.
VisemeTable ParseVisemeTable(const std::string& text, const std::string& source);

}  // namespace facemo
