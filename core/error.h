// The project's single error policy (docs/CONVENTIONS.md, "One error policy").
//
// Bad input or bad files throw facemo::Error naming the file, the field and what was expected.
// Callers add context on the way up with WithContext / Rethrow; main prints the chain once.
// Usage mistakes throw facemo::UsageError (exit code 2). A caller breaking a function's contract
// (arrays of mismatched sizes, say) throws facemo::Error naming the function: a bug, reported
// like any other error, never an abort that loses the outputs of a long run.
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

}  // namespace facemo
