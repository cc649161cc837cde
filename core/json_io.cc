#include "core/json_io.h"

#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facemo {

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseJson(text.str(), path.string());
}

nlohmann::json ParseJson(std::string_view text, const std::string& source) {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // e.what() carries "line L, column C" when the parser knows it.
    throw Error(source + ": not valid JSON: " + e.what());
  } catch (const nlohmann::json::exception& e) {
    // e.g. a number beyond double ("1e999"): out_of_range 406.
    throw Error(source + ": not a JSON file facemo can hold: " + e.what());
  }
}

void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j) {
  WriteTextFileAtomically(path, j.dump(2) + "\n");
}

JsonFields::JsonFields(const nlohmann::json& j, std::string source, std::string prefix)
    : j_(j), source_(std::move(source)), prefix_(std::move(prefix)) {
  if (!j_.is_object()) {
    throw Error(source_ + ": " + (prefix_.empty() ? std::string("top level") : prefix_) +
                ": expected a JSON object, found " + j_.type_name());
  }
}

void JsonFields::Fail(const std::string& key, const std::string& expected) const {
  std::string found = "nothing";
  if (j_.contains(key)) {
    const nlohmann::json& v = j_.at(key);
    found = std::string(v.type_name()) + " " + v.dump().substr(0, 40);
  }
  ThrowFieldError(source_, prefix_ + key, expected, found);
}

const nlohmann::json& JsonFields::Required(const std::string& key, const char* expected) const {
  if (!j_.contains(key)) Fail(key, expected);
  return j_.at(key);
}

bool JsonFields::Has(const std::string& key) const {
  return j_.contains(key) && !j_.at(key).is_null();
}

std::string JsonFields::String(const std::string& key) const {
  const nlohmann::json& v = Required(key, "a string");
  if (!v.is_string()) Fail(key, "a string");
  return v.get<std::string>();
}
std::string JsonFields::String(const std::string& key, const std::string& fallback) const {
  return Has(key) ? String(key) : fallback;
}

double JsonFields::Number(const std::string& key) const {
  const nlohmann::json& v = Required(key, "a number");
  if (!v.is_number()) Fail(key, "a number");
  return v.get<double>();
}
double JsonFields::Number(const std::string& key, double fallback) const {
  return Has(key) ? Number(key) : fallback;
}

int64_t JsonFields::Integer(const std::string& key) const {
  const nlohmann::json& v = Required(key, "an integer");
  if (!v.is_number_integer()) Fail(key, "an integer");
  return v.get<int64_t>();
}
int64_t JsonFields::Integer(const std::string& key, int64_t fallback) const {
  return Has(key) ? Integer(key) : fallback;
}

bool JsonFields::Bool(const std::string& key, bool fallback) const {
  if (!Has(key)) return fallback;
  const nlohmann::json& v = j_.at(key);
  if (!v.is_boolean()) Fail(key, "true or false");
  return v.get<bool>();
}

const nlohmann::json& JsonFields::Array(const std::string& key) const {
  const nlohmann::json& v = Required(key, "an array");
  if (!v.is_array()) Fail(key, "an array");
  return v;
}

JsonFields JsonFields::Object(const std::string& key) const {
  const nlohmann::json& v = Required(key, "an object");
  if (!v.is_object()) Fail(key, "an object");
  return JsonFields(v, source_, prefix_ + key + ".");
}

void JsonFields::CheckVersion(const std::string& format, int supported) const {
  const std::string got = String("format", "");
  if (got != format) Fail("format", "\"" + format + "\"");
  const int64_t version = Integer("version");
  if (version < 1 || version > supported) {
    Fail("version", "a " + format + " version from 1 to " + std::to_string(supported) +
                        " (this build of facemo reads up to " + std::to_string(supported) + ")");
  }
}

}  // namespace facemo
