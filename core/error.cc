#include "core/error.h"

#include <filesystem>

namespace facemo {

void ThrowFieldError(const std::string& file, const std::string& field, const std::string& expected,
                     const std::string& found) {
  std::string msg = file.empty() ? std::string() : file + ": ";
  msg += field + ": expected " + expected;
  if (!found.empty()) msg += ", found " + found;
  throw Error(msg);
}

namespace {

// std::filesystem's errors read "filesystem error: cannot create directories: Not a directory
// [p1] [p2]"; facemo's messages start with the file: "p1: cannot create directories: Not a
// directory (p2)".
std::string Describe(const std::exception& e) {
  const auto* fe = dynamic_cast<const std::filesystem::filesystem_error*>(&e);
  if (fe == nullptr || fe->path1().empty()) return e.what();
  std::string what = fe->what();
  const std::string prefix = "filesystem error: ";
  if (what.rfind(prefix, 0) == 0) what.erase(0, prefix.size());
  const size_t bracket = what.find(" [");
  if (bracket != std::string::npos) what.erase(bracket);
  std::string out = fe->path1().string() + ": " + what;
  if (!fe->path2().empty()) out += " (to " + fe->path2().string() + ")";
  return out;
}

void AppendChain(const std::exception& e, std::string& out, int depth) {
  if (depth > 0) out += "\n  caused by: ";
  out += Describe(e);
  try {
    std::rethrow_if_nested(e);
  } catch (const std::exception& inner) {
    AppendChain(inner, out, depth + 1);
  } catch (...) {
    out += "\n  caused by: unknown exception";
  }
}

bool ChainHasUsage(const std::exception& e) {
  if (dynamic_cast<const UsageError*>(&e) != nullptr) return true;
  try {
    std::rethrow_if_nested(e);
  } catch (const std::exception& inner) {
    return ChainHasUsage(inner);
  } catch (...) {
  }
  return false;
}

}  // namespace

std::string FormatErrorChain(const std::exception& e) {
  std::string out;
  AppendChain(e, out, 0);
  return out;
}

bool IsUsageError(const std::exception& e) { return ChainHasUsage(e); }

void CheckFailed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "facemo: internal check failed at %s:%d: %s (%s)\n", file, line, expr,
               msg.c_str());
  std::abort();
}

}  // namespace facemo
