#include "core/error.h"

namespace facemo {

void ThrowFieldError(const std::string& file, const std::string& field, const std::string& expected,
                     const std::string& found) {
  std::string msg = file.empty() ? std::string() : file + ": ";
  msg += field + ": expected " + expected;
  if (!found.empty()) msg += ", found " + found;
  throw Error(msg);
}

namespace {

void AppendChain(const std::exception& e, std::string& out, int depth) {
  if (depth > 0) out += "\n  caused by: ";
  out += e.what();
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
