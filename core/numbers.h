// Locale-proof number text for our text files (CSV, TRC, labels, Scheme): std::to_chars and
// std::from_chars never consult LC_NUMERIC, unlike printf and strtod.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace facemo {

// Fixed-point text with `decimals` digits after the point ("1.250000").
std::string FormatFixed(double value, int decimals);

// The shortest text that reads back as the same double ("0.1", "100", "145.631", "nan").
std::string FormatShortest(double value);
// `digits` significant digits ("%.*g" without the locale).
std::string FormatSignificant(double value, int digits);

// The whole of `text` (surrounding blanks and a leading '+' allowed) as a number; false if not.
bool ParseNumber(std::string_view text, double& value);
// The same for a whole number in int64 range ("12", " +7 "); false for "12.5", "1e3", "12abc".
bool ParseInteger(std::string_view text, int64_t& value);

// The p-quantile (0..1) of `values` by nearest rank (no interpolation); 0 when there are none.
double Percentile(std::vector<double> values, double p);

}  // namespace facemo
