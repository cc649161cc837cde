#include "core/error.h"

#include <filesystem>
#include <new>

namespace facemo {

void ThrowFieldError(const std::string& file, const std::string& field, const std::string& expected,
                     const std::string& found) {
  std::string msg = file.empty() ? std::string() : file + ": ";
  msg += field + ": expected " + expected;
  if (!found.empty()) msg += ", found " + found;
  throw Error(msg);
}

namespace {

// nlohmann::json's messages start "[json.exception.type_error.302] "; tinygltf passes them on.
std::string WithoutJsonTag(std::string what) {
  for (size_t at; (at = what.find("[json.exception.")) != std::string::npos;) {
    const size_t end = what.find("] ", at);
    if (end == std::string::npos) break;
    what.erase(at, end + 2 - at);
  }
  return what;
}

// Library exceptions are never shown raw (docs/CONVENTIONS.md, "One error policy"): facemo's own
// messages as they are, the rest named for what they are. std::filesystem's errors read
// "filesystem error: cannot create directories: Not a directory [p1] [p2]"; facemo's messages
// start with the file: "p1: cannot create directories: Not a directory (p2)".
std::string Describe(const std::exception& e) {
  if (dynamic_cast<const Error*>(&e) != nullptr) return WithoutJsonTag(e.what());
  if (dynamic_cast<const std::bad_alloc*>(&e) != nullptr)
    return "out of memory (an input asks for more than this machine holds)";
  const auto* fe = dynamic_cast<const std::filesystem::filesystem_error*>(&e);
  if (fe == nullptr)
    return "unexpected error inside a library (please report it): " + WithoutJsonTag(e.what());
  if (fe->path1().empty()) return e.what();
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

}  // namespace facemo
