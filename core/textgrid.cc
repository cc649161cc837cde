#include "core/textgrid.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/numbers.h"

namespace facemo {
namespace {

// UTF-16 (with BOM) to UTF-8; Praat writes UTF-16 when a label needs it.
std::string ToUtf8(const std::string& raw) {
  if (raw.size() < 2) return raw;
  const auto b0 = static_cast<unsigned char>(raw[0]), b1 = static_cast<unsigned char>(raw[1]);
  const bool le = b0 == 0xff && b1 == 0xfe, be = b0 == 0xfe && b1 == 0xff;
  if (!le && !be)
    return raw.size() >= 3 && raw.compare(0, 3, "\xEF\xBB\xBF") == 0 ? raw.substr(3) : raw;
  std::string out;
  for (size_t i = 2; i + 1 < raw.size(); i += 2) {
    uint32_t c =
        le ? (static_cast<unsigned char>(raw[i]) | (static_cast<unsigned char>(raw[i + 1]) << 8))
           : ((static_cast<unsigned char>(raw[i]) << 8) | static_cast<unsigned char>(raw[i + 1]));
    if (c >= 0xd800 && c < 0xdc00 && i + 3 < raw.size()) {  // surrogate pair
      const uint32_t lo = le ? (static_cast<unsigned char>(raw[i + 2]) |
                                (static_cast<unsigned char>(raw[i + 3]) << 8))
                             : ((static_cast<unsigned char>(raw[i + 2]) << 8) |
                                static_cast<unsigned char>(raw[i + 3]));
      c = 0x10000 + ((c - 0xd800) << 10) + (lo - 0xdc00);
      i += 2;
    }
    if (c < 0x80)
      out += static_cast<char>(c);
    else if (c < 0x800)
      out += static_cast<char>(0xc0 | (c >> 6)), out += static_cast<char>(0x80 | (c & 0x3f));
    else if (c < 0x10000)
      out += static_cast<char>(0xe0 | (c >> 12)),
          out += static_cast<char>(0x80 | ((c >> 6) & 0x3f)),
          out += static_cast<char>(0x80 | (c & 0x3f));
    else
      out += static_cast<char>(0xf0 | (c >> 18)),
          out += static_cast<char>(0x80 | ((c >> 12) & 0x3f)),
          out += static_cast<char>(0x80 | ((c >> 6) & 0x3f)),
          out += static_cast<char>(0x80 | (c & 0x3f));
  }
  return out;
}

// Praat's two text layouts carry the same values in the same order; the long one adds "key ="
// labels and "[n]" indices. Tokens: quoted strings ("" escapes a quote), numbers, <flags>.
struct Token {
  enum Kind { kString, kNumber, kFlag } kind;
  std::string text;
  int line;
};

std::vector<Token> Tokenize(const std::string& s) {
  std::vector<Token> out;
  int line = 1;
  for (size_t i = 0; i < s.size();) {
    const char c = s[i];
    if (c == '\n') ++line;
    if (c == '"') {
      std::string t;
      for (++i; i < s.size(); ++i) {
        if (s[i] == '"') {
          if (i + 1 < s.size() && s[i + 1] == '"')
            t += '"', ++i;
          else
            break;
        } else {
          if (s[i] == '\n') ++line;
          t += s[i];
        }
      }
      out.push_back({Token::kString, t, line});
      ++i;
    } else if (c == '[') {
      while (i < s.size() && s[i] != ']') ++i;
      ++i;
    } else if (c == '<') {
      const size_t end = s.find('>', i);
      out.push_back({Token::kFlag,
                     s.substr(i, end == std::string::npos ? std::string::npos : end - i + 1),
                     line});
      i = end == std::string::npos ? s.size() : end + 1;
    } else if (c == '!') {  // comment to the end of the line (short layout)
      while (i < s.size() && s[i] != '\n') ++i;
    } else if ((c >= '0' && c <= '9') || c == '-' || c == '.') {
      const size_t start = i;
      while (i < s.size() && (std::isdigit(static_cast<unsigned char>(s[i])) || s[i] == '.' ||
                              s[i] == '-' || s[i] == '+' || s[i] == 'e' || s[i] == 'E')) {
        ++i;
      }
      out.push_back({Token::kNumber, s.substr(start, i - start), line});
    } else if (std::isalpha(static_cast<unsigned char>(c))) {
      while (i < s.size() && (std::isalnum(static_cast<unsigned char>(s[i])) || s[i] == '_'))
        ++i;  // a key
    } else {
      ++i;
    }
  }
  return out;
}

class Reader {
 public:
  Reader(std::vector<Token> t, std::string source) : t_(std::move(t)), source_(std::move(source)) {}
  const Token& Next(const char* what) {
    if (pos_ >= t_.size())
      throw Error(source_ + ": expected " + what + ", found the end of the file");
    return t_[pos_++];
  }
  std::string String(const char* what) {
    const Token& k = Next(what);
    if (k.kind != Token::kString) Fail(k, what);
    return k.text;
  }
  double Number(const char* what) {
    const Token& k = Next(what);
    double v = 0;
    if (k.kind != Token::kNumber || !ParseNumber(k.text, v) || !std::isfinite(v)) Fail(k, what);
    return v;
  }
  int64_t Count(const char* what, int64_t max) {
    const double v = Number(what);
    if (v < 0 || v > static_cast<double>(max) ||
        v != static_cast<double>(static_cast<int64_t>(v))) {
      throw Error(source_ + ": " + what + ": expected a count of at most " + std::to_string(max) +
                  ", found " + std::to_string(v));
    }
    return static_cast<int64_t>(v);
  }
  bool Flag() {
    if (pos_ < t_.size() && t_[pos_].kind == Token::kFlag) return t_[pos_++].text == "<exists>";
    return true;
  }
  size_t remaining() const { return t_.size() - pos_; }
  [[noreturn]] void Fail(const Token& k, const char* what) {
    throw Error(source_ + ": line " + std::to_string(k.line) + ": expected " + what + ", found '" +
                k.text.substr(0, 30) + "'");
  }

 private:
  std::vector<Token> t_;
  size_t pos_ = 0;
  std::string source_;
};

std::string Quote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

const TextGridTier* TextGrid::Find(const std::string& name) const {
  for (const auto& t : tiers) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

TextGrid ReadTextGrid(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::ostringstream raw;
  raw << in.rdbuf();
  return ParseTextGrid(raw.str(), path.string());
}

TextGrid ReadTextGridBytes(std::span<const uint8_t> bytes, const std::string& name) {
  return ParseTextGrid(std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                       name);
}

TextGrid ParseTextGrid(const std::string& text, const std::string& name) {
  Reader r(Tokenize(ToUtf8(text)), name);
  if (r.String("File type = \"ooTextFile\"") != "ooTextFile")
    throw Error(name + ": expected a Praat text file (ooTextFile)");
  if (r.String("Object class = \"TextGrid\"") != "TextGrid")
    throw Error(name + ": expected Object class \"TextGrid\"");
  TextGrid g;
  g.xmin_s = r.Number("xmin");
  g.xmax_s = r.Number("xmax");
  if (!r.Flag()) return g;  // <absent>: no tiers
  // Every item needs at least three tokens: bound the counts by what the file holds.
  const int64_t tiers = r.Count("the tier count", static_cast<int64_t>(r.remaining()));
  for (int64_t k = 0; k < tiers; ++k) {
    TextGridTier t;
    const std::string cls = r.String("a tier class (\"IntervalTier\" or \"TextTier\")");
    if (cls != "IntervalTier" && cls != "TextTier")
      throw Error(name + ": tier " + std::to_string(k + 1) +
                  ": expected IntervalTier or TextTier, found " + cls);
    t.interval = cls == "IntervalTier";
    t.name = r.String("a tier name");
    t.xmin_s = r.Number("the tier's xmin");
    t.xmax_s = r.Number("the tier's xmax");
    const int64_t n =
        r.Count("the item count", static_cast<int64_t>(r.remaining() / (t.interval ? 3 : 2)));
    for (int64_t i = 0; i < n; ++i) {
      TimedLabel l;
      l.start_s = r.Number(t.interval ? "an interval's xmin" : "a point's time");
      l.end_s = t.interval ? r.Number("an interval's xmax") : l.start_s;
      l.label = r.String(t.interval ? "an interval's text" : "a point's mark");
      if (l.end_s < l.start_s)
        throw Error(name + ": tier '" + t.name + "' item " + std::to_string(i + 1) +
                    ": expected xmax >= xmin");
      t.items.push_back(l);
    }
    g.tiers.push_back(std::move(t));
  }
  return g;
}

void WriteTextGrid(const std::filesystem::path& path, const TextGrid& g) {
  std::string s = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n";
  s += "xmin = " + FormatFixed(g.xmin_s, 6) + "\nxmax = " + FormatFixed(g.xmax_s, 6) +
       "\ntiers? <exists>\n";
  s += "size = " + std::to_string(g.tiers.size()) + "\nitem []:\n";
  for (size_t k = 0; k < g.tiers.size(); ++k) {
    const TextGridTier& t = g.tiers[k];
    s += "    item [" + std::to_string(k + 1) + "]:\n";
    s +=
        std::string("        class = ") + (t.interval ? "\"IntervalTier\"" : "\"TextTier\"") + "\n";
    s += "        name = " + Quote(t.name) + "\n";
    s += "        xmin = " + FormatFixed(t.xmin_s, 6) +
         "\n        xmax = " + FormatFixed(t.xmax_s, 6) + "\n";
    s += std::string("        ") + (t.interval ? "intervals" : "points") +
         ": size = " + std::to_string(t.items.size()) + "\n";
    for (size_t i = 0; i < t.items.size(); ++i) {
      const TimedLabel& l = t.items[i];
      s += std::string("        ") + (t.interval ? "intervals" : "points") + " [" +
           std::to_string(i + 1) + "]:\n";
      if (t.interval) {
        s += "            xmin = " + FormatFixed(l.start_s, 6) +
             "\n            xmax = " + FormatFixed(l.end_s, 6) + "\n";
        s += "            text = " + Quote(l.label) + "\n";
      } else {
        s += "            number = " + FormatFixed(l.start_s, 6) +
             "\n            mark = " + Quote(l.label) + "\n";
      }
    }
  }
  WriteTextFileAtomically(path, s);
}

}  // namespace facemo
