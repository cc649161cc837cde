// The checks an options struct's Check() is made of (as COLMAP's CHECK_OPTION_* and Ceres'
// Solver::Options::IsValid): each throws facemo::UsageError "option NAME = VALUE: expected WHAT",
// naming the field, the value given and what it must be.
#pragma once

#include <string>

namespace facemo {

// Throws unless `ok`.
void CheckOption(bool ok, const std::string& name, double value, const std::string& expected);
void CheckOption(bool ok, const std::string& name, const std::string& value,
                 const std::string& expected);
// low <= value <= high (NaN fails); the message says "LOW..HIGH UNIT".
void CheckRange(const std::string& name, double value, double low, double high,
                const std::string& unit = "");
// value > 0 and finite.
void CheckPositive(const std::string& name, double value, const std::string& unit = "");

}  // namespace facemo
