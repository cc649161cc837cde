#include "core/numbers.h"

#include <algorithm>
#include <charconv>

namespace facemo {

std::string FormatFixed(double value, int decimals) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::fixed, decimals);
  return std::string(buf, r.ptr);
}

std::string FormatShortest(double value) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, r.ptr);
}

std::string FormatSignificant(double value, int digits) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::general, digits);
  return std::string(buf, r.ptr);
}

namespace {

// Surrounding blanks and a leading '+' off; empty if only blanks.
std::string_view NumberText(std::string_view text) {
  const size_t b = text.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const size_t e = text.find_last_not_of(" \t\r\n");
  text = text.substr(b, e - b + 1);
  if (text[0] == '+') text.remove_prefix(1);
  return text;
}

template <typename T>
bool ParseWhole(std::string_view text, T& value) {
  text = NumberText(text);
  if (text.empty()) return false;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

}  // namespace

bool ParseNumber(std::string_view text, double& value) { return ParseWhole(text, value); }

bool ParseInteger(std::string_view text, int64_t& value) { return ParseWhole(text, value); }

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  const size_t k = std::min(values.size() - 1,
                            static_cast<size_t>(std::max(0.0, p) * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace facemo
