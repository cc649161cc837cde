// Reading and writing our JSON files with errors that name the file and the field.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace facemo {

// Parses a JSON file; throws facemo::Error "<path>: line L, column C: <what>" on bad JSON.
nlohmann::json ReadJsonFile(const std::filesystem::path& path);
// The same for text in memory; `source` names it in messages.
nlohmann::json ParseJson(std::string_view text, const std::string& source);

// Runs `read`; a type or key error of the JSON library inside it (a file of the right syntax but
// not the expected shape) becomes a facemo::Error naming `path`.
template <typename Fn>
auto WithJsonErrors(const std::filesystem::path& path, Fn&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const nlohmann::json::exception& e) {
    throw Error(path.string() + ": " + e.what());
  }
}
// Pretty-printed (2 spaces), newline-terminated, written atomically.
void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j);

// A view on one JSON object that names `source` and the field path in every error.
class JsonFields {
 public:
  JsonFields(const nlohmann::json& j, std::string source, std::string prefix = "");

  bool Has(const std::string& key) const;
  std::string String(const std::string& key) const;
  std::string String(const std::string& key, const std::string& fallback) const;
  double Number(const std::string& key) const;
  double Number(const std::string& key, double fallback) const;
  int64_t Integer(const std::string& key) const;
  int64_t Integer(const std::string& key, int64_t fallback) const;
  bool Bool(const std::string& key, bool fallback) const;
  const nlohmann::json& Array(const std::string& key) const;  // required array
  JsonFields Object(const std::string& key) const;            // required object
  const nlohmann::json& json() const { return j_; }
  std::string FieldName(const std::string& key) const { return prefix_ + key; }
  [[noreturn]] void Fail(const std::string& key, const std::string& expected) const;

  // The integer "version" field, checked against what this build reads.
  void CheckVersion(const std::string& format, int supported) const;

 private:
  const nlohmann::json& Required(const std::string& key, const char* expected) const;

  const nlohmann::json& j_;
  std::string source_;
  std::string prefix_;
};

}  // namespace facemo
