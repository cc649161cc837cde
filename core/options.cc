#include "core/options.h"

#include <cmath>

#include "core/error.h"
#include "core/numbers.h"

namespace facemo {

void CheckOption(bool ok, const std::string& name, const std::string& value,
                 const std::string& expected) {
  if (!ok) throw UsageError("option " + name + " = " + value + ": expected " + expected);
}

void CheckOption(bool ok, const std::string& name, double value, const std::string& expected) {
  CheckOption(ok, name, FormatShortest(value), expected);
}

void CheckRange(const std::string& name, double value, double low, double high,
                const std::string& unit) {
  CheckOption(value >= low && value <= high, name, value,
              FormatShortest(low) + ".." + FormatShortest(high) + (unit.empty() ? "" : " " + unit));
}

void CheckPositive(const std::string& name, double value, const std::string& unit) {
  CheckOption(value > 0 && std::isfinite(value), name, value,
              "> 0" + (unit.empty() ? "" : " " + unit));
}

}  // namespace facemo
