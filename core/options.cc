#include "core/options.h"

#include <charconv>
#include <cmath>

#include "core/error.h"

namespace facemo {
namespace {

// The shortest text that reads back as the same double ("0.1", "30", "nan").
std::string Shortest(double v) {
  char buffer[64];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, r.ptr);
}

}  // namespace

void CheckOption(bool ok, const std::string& name, const std::string& value,
                 const std::string& expected) {
  if (!ok) throw UsageError("option " + name + " = " + value + ": expected " + expected);
}

void CheckOption(bool ok, const std::string& name, double value, const std::string& expected) {
  CheckOption(ok, name, Shortest(value), expected);
}

void CheckRange(const std::string& name, double value, double low, double high,
                const std::string& unit) {
  CheckOption(value >= low && value <= high, name, value,
              Shortest(low) + ".." + Shortest(high) + (unit.empty() ? "" : " " + unit));
}

void CheckPositive(const std::string& name, double value, const std::string& unit) {
  CheckOption(value > 0 && std::isfinite(value), name, value,
              "> 0" + (unit.empty() ? "" : " " + unit));
}

}  // namespace facemo
