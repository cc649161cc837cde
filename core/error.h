// The project's single error policy (docs/CONVENTIONS.md, "One error policy").
//
// Bad input or bad files throw facemo::Error naming the file, the field and what was expected.
// Callers add context on the way up with WithContext / Rethrow; main prints the chain once.
// Usage mistakes throw facemo::UsageError (exit code 2). Broken invariants use FACEMO_CHECK,
// which aborts with file:line: those are bugs, never bad input.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>

namespace facemo {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The user asked for something the command cannot do (bad flag combination, bad value): exit 2.
class UsageError : public Error {
 public:
  using Error::Error;
};

// Throws Error("<file>: <field>: expected <expected>, found <found>").
[[noreturn]] void ThrowFieldError(const std::string& file, const std::string& field,
                                  const std::string& expected, const std::string& found);

// Runs fn(); if it throws, rethrows nested inside Error(context) so the chain reads outside-in.
template <typename Fn>
decltype(auto) WithContext(const std::string& context, Fn&& fn) {
  try {
    return std::forward<Fn>(fn)();
  } catch (...) {
    std::throw_with_nested(Error(context));
  }
}

// The messages of a (possibly nested) exception, outermost first.
std::string FormatErrorChain(const std::exception& e);

// True if e or any exception nested in it is a UsageError.
bool IsUsageError(const std::exception& e);

[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace facemo

#define FACEMO_CHECK(expr, msg)                                           \
  do {                                                                    \
    if (!(expr)) ::facemo::CheckFailed(#expr, __FILE__, __LINE__, (msg)); \
  } while (0)
