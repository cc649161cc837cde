#include "core/c3d.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <span>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facemo {
namespace {

constexpr size_t kBlock = 512;
constexpr uint8_t kParameterKey = 0x50;
constexpr int kHeaderEventCapacity = 18;

// ---- Number encodings of the three processor types ------------------------------------------

uint16_t LoadU16(const uint8_t* p, C3dProcessor proc) {
  return proc == C3dProcessor::kMips ? static_cast<uint16_t>((p[0] << 8) | p[1])
                                     : static_cast<uint16_t>(p[0] | (p[1] << 8));
}
int16_t LoadI16(const uint8_t* p, C3dProcessor proc) {
  return static_cast<int16_t>(LoadU16(p, proc));
}
uint32_t LoadU32Le(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

float LoadFloat(const uint8_t* p, C3dProcessor proc) {
  switch (proc) {
    case C3dProcessor::kIntel:
      return std::bit_cast<float>(LoadU32Le(p));
    case C3dProcessor::kMips: {
      const uint8_t le[4] = {p[3], p[2], p[1], p[0]};
      return std::bit_cast<float>(LoadU32Le(le));
    }
    case C3dProcessor::kDec: {
      // VAX F_floating: the two 16-bit halves are swapped against IEEE, and the exponent bias
      // (128, hidden bit before the binary point) makes the same bits worth 4x an IEEE float.
      // Exponent 0 is zero (or a reserved operand with the sign set, read as zero).
      const uint8_t le[4] = {p[2], p[3], p[0], p[1]};
      const uint32_t u = LoadU32Le(le);
      if (((u >> 23) & 0xffu) == 0) return 0.0f;
      return std::bit_cast<float>(u) * 0.25f;
    }
  }
  return 0.0f;
}

void StoreU16(uint8_t* p, uint16_t v, C3dProcessor proc) {
  if (proc == C3dProcessor::kMips) {
    p[0] = static_cast<uint8_t>(v >> 8);
    p[1] = static_cast<uint8_t>(v);
  } else {
    p[0] = static_cast<uint8_t>(v);
    p[1] = static_cast<uint8_t>(v >> 8);
  }
}
void StoreI16(uint8_t* p, int16_t v, C3dProcessor proc) {
  StoreU16(p, static_cast<uint16_t>(v), proc);
}

void StoreFloat(uint8_t* p, float v, C3dProcessor proc) {
  uint32_t u = std::bit_cast<uint32_t>(v);
  switch (proc) {
    case C3dProcessor::kIntel:
      for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(u >> (8 * i));
      return;
    case C3dProcessor::kMips:
      for (int i = 0; i < 4; ++i) p[3 - i] = static_cast<uint8_t>(u >> (8 * i));
      return;
    case C3dProcessor::kDec: {
      const uint32_t exponent = (u >> 23) & 0xffu;
      if (exponent == 0) {
        u = 0;  // IEEE zero and denormals: below VAX's range
      } else if (exponent >= 0xfe) {
        u = (u & 0x80000000u) | 0x7fffffffu;  // +-largest VAX value (no inf/NaN in VAX)
      } else {
        u += 2u << 23;  // x4
      }
      const uint8_t le[4] = {static_cast<uint8_t>(u), static_cast<uint8_t>(u >> 8),
                             static_cast<uint8_t>(u >> 16), static_cast<uint8_t>(u >> 24)};
      p[0] = le[2];
      p[1] = le[3];
      p[2] = le[0];
      p[3] = le[1];
      return;
    }
  }
}

bool IEquals(const std::string& a, const std::string& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::toupper(static_cast<unsigned char>(x)) ==
                  std::toupper(static_cast<unsigned char>(y));
         });
}

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string TrimRight(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

// ---- File access with every read bounded by the file size -----------------------------------

// A file, or bytes already in memory (ReadC3dBytes: the fuzz target, a network buffer), read
// through one interface whose every read is checked against the size.
class InFile {
 public:
  explicit InFile(const std::filesystem::path& path) : path_(path.string()) {
    file_ = std::fopen(path.c_str(), "rb");
    if (file_ == nullptr) throw Error(path_ + ": cannot open: " + std::strerror(errno));
    std::fseek(file_, 0, SEEK_END);
    size_ = static_cast<uint64_t>(std::ftell(file_));
    std::fseek(file_, 0, SEEK_SET);
  }
  InFile(std::span<const uint8_t> bytes, std::string name)
      : path_(std::move(name)), memory_(bytes.data()), size_(bytes.size()) {}
  ~InFile() {
    if (file_) std::fclose(file_);
  }
  InFile(const InFile&) = delete;
  InFile& operator=(const InFile&) = delete;

  uint64_t size() const { return size_; }
  const std::string& path() const { return path_; }

  void ReadAt(uint64_t offset, void* out, size_t bytes, const char* what) {
    if (offset > size_ || bytes > size_ - offset) {
      throw Error(path_ + ": " + what + ": expected " + std::to_string(bytes) +
                  " bytes at offset " + std::to_string(offset) + ", but the file has " +
                  std::to_string(size_) + " bytes");
    }
    Seek(offset);
    ReadNext(out, bytes, what);
  }
  // Sequential read after a ReadAt/Seek.
  void Seek(uint64_t offset) {
    position_ = std::min(offset, size_);
    if (file_) std::fseek(file_, static_cast<long>(position_), SEEK_SET);
  }
  void ReadNext(void* out, size_t bytes, const char* what) {
    if (bytes > size_ - position_) throw Error(path_ + ": " + what + ": read failed");
    if (memory_) {
      if (bytes) std::memcpy(out, memory_ + position_, bytes);
    } else if (std::fread(out, 1, bytes, file_) != bytes) {
      throw Error(path_ + ": " + what + ": read failed");
    }
    position_ += bytes;
  }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  const uint8_t* memory_ = nullptr;
  uint64_t size_ = 0;
  uint64_t position_ = 0;
};

// ---- Parameter section ----------------------------------------------------------------------

// One entry of the parameter section being read: its bytes end at `end` (where the entry's
// offset points), `p` is the read position.
struct EntryReader {
  const std::vector<uint8_t>& section;
  const std::string& path;
  std::vector<std::string>& warnings;
  std::string name;
  size_t p = 0;
  size_t end = 0;

  void Need(size_t bytes, const char* what) const {
    if (p + bytes > end) {
      throw Error(path + ": parameter '" + name + "': " + what + " runs past the entry's end (" +
                  std::to_string(p + bytes) + " > " + std::to_string(end) + ")");
    }
  }
  std::string Description() {
    // Quirk (BTK's badParameterOffset.c3d, and some older writers): the description-length
    // byte is missing and the offset points straight at the next entry. Take what fits.
    if (p >= end) return std::string();
    size_t len = section[p++];
    if (p + len > end) {
      warnings.push_back("parameter '" + name + "': description runs past its entry; cut short");
      len = end - p;
    }
    std::string d(reinterpret_cast<const char*>(&section[p]), len);
    p += len;
    return TrimRight(d);
  }
};

// A parameter's type, dimensions, data (converted to the host's numbers) and description.
C3dParameter ReadParameterEntry(EntryReader& e, bool locked, C3dProcessor proc) {
  const std::vector<uint8_t>& section = e.section;
  C3dParameter prm;
  prm.name = TrimRight(e.name);
  prm.locked = locked;
  e.Need(2, "type and dimension count");
  const int8_t type = static_cast<int8_t>(section[e.p]);
  if (type != -1 && type != 1 && type != 2 && type != 4) {
    throw Error(e.path + ": parameter '" + prm.name + "': type: expected -1, 1, 2 or 4, found " +
                std::to_string(type));
  }
  prm.type = static_cast<C3dType>(type);
  const size_t ndims = section[e.p + 1];
  e.p += 2;
  if (ndims > 7) {
    throw Error(e.path + ": parameter '" + prm.name +
                "': dimension count: expected at most 7, found " + std::to_string(ndims));
  }
  e.Need(ndims, "dimensions");
  size_t count = 1;
  for (size_t d = 0; d < ndims; ++d) {
    prm.dims.push_back(section[e.p + d]);
    count *= section[e.p + d];
  }
  e.p += ndims;
  const size_t data_bytes = count * prm.element_size();
  // The quirk below pads a short entry; never beyond what a parameter section can hold (a
  // fuzzed 255^7-element declaration asked for 42 GB here).
  if (data_bytes > e.end - e.p && data_bytes > section.size()) {
    throw Error(e.path + ": parameter '" + prm.name + "': dimensions: declare " +
                std::to_string(data_bytes) + " data bytes, more than the whole parameter " +
                "section (" + std::to_string(section.size()) + " bytes)");
  }
  prm.bytes.assign(data_bytes, prm.type == C3dType::kChar ? ' ' : 0);
  // Quirk (BTK's badParameterOffset.c3d: ANALOG:UNITS declares 4 x 32 characters in a
  // 10-byte entry): the offsets chain the entries, so trust the offset and keep the bytes
  // the entry holds; the rest stays blank.
  size_t present = data_bytes;
  if (e.p + data_bytes > e.end) {
    present = (e.end - e.p) / prm.element_size() * prm.element_size();
    e.warnings.push_back("parameter '" + prm.name + "': declares " + std::to_string(data_bytes) +
                         " data bytes, its entry holds " + std::to_string(present) +
                         "; the rest is left blank");
    count = present / prm.element_size();
  }
  const uint8_t* src = &section[e.p];
  if (prm.type == C3dType::kInt16) {
    for (size_t i = 0; i < count; ++i) {
      const int16_t v = LoadI16(src + 2 * i, proc);
      std::memcpy(&prm.bytes[2 * i], &v, 2);
    }
  } else if (prm.type == C3dType::kFloat) {
    for (size_t i = 0; i < count; ++i) {
      const float v = LoadFloat(src + 4 * i, proc);
      std::memcpy(&prm.bytes[4 * i], &v, 4);
    }
  } else if (present > 0) {
    std::memcpy(prm.bytes.data(), src, present);
  }
  e.p += present;
  prm.description = e.Description();
  return prm;
}

// A group definition; a group seen again (its parameters came first) takes the new name.
void AddGroup(C3dParameters& params, C3dGroup g) {
  bool merged = false;
  for (auto& existing : params.groups) {
    if (existing.id == g.id) {
      existing.name = g.name;
      existing.description = g.description;
      existing.locked = g.locked;
      merged = true;
    }
  }
  if (!merged) params.groups.push_back(std::move(g));
}

// Parses the parameter section bytes [0, section.size()) (the 4-byte section header included).
C3dParameters ParseParameters(const std::vector<uint8_t>& section, C3dProcessor proc,
                              const std::string& path, std::vector<std::string>& warnings) {
  C3dParameters params;
  std::vector<std::pair<int, C3dParameter>> pending;  // group id, parameter
  size_t pos = 4;
  const size_t end = section.size();
  while (pos + 2 <= end) {
    const int8_t name_len_signed = static_cast<int8_t>(section[pos]);
    const int group_id = static_cast<int8_t>(section[pos + 1]);
    if (name_len_signed == 0 || group_id == 0) break;  // end of the section
    const size_t name_len = static_cast<size_t>(std::abs(name_len_signed));
    const size_t name_pos = pos + 2;
    const size_t offset_pos = name_pos + name_len;
    if (offset_pos + 2 > end) {
      warnings.push_back("parameter section ends inside an entry at byte " + std::to_string(pos) +
                         "; the rest of the section is ignored");
      break;
    }
    const int offset = LoadI16(&section[offset_pos], proc);
    // The entry's own end: where the offset points; 0 marks the last entry.
    EntryReader entry{section,
                      path,
                      warnings,
                      std::string(reinterpret_cast<const char*>(&section[name_pos]), name_len),
                      offset_pos + 2,
                      offset <= 0 ? end : std::min(end, offset_pos + static_cast<size_t>(offset))};
    const bool locked = name_len_signed < 0;
    if (group_id < 0) {
      C3dGroup g;
      g.id = -group_id;
      g.name = TrimRight(entry.name);
      g.locked = locked;
      g.description = entry.Description();
      AddGroup(params, std::move(g));
    } else {
      pending.emplace_back(group_id, ReadParameterEntry(entry, locked, proc));
    }
    if (offset <= 0) break;
    pos = offset_pos + static_cast<size_t>(offset);
  }
  for (auto& pp : pending) {
    const int group_id = pp.first;  // not a structured binding: clang 14 cannot capture one
    C3dParameter& parameter = pp.second;
    auto it = std::find_if(params.groups.begin(), params.groups.end(),
                           [&](const C3dGroup& g) { return g.id == group_id; });
    if (it == params.groups.end()) {
      warnings.push_back("parameter '" + parameter.name + "' names group id " +
                         std::to_string(group_id) + ", which is not defined; group created");
      C3dGroup g;
      g.id = group_id;
      g.name = "GROUP" + std::to_string(group_id);
      params.groups.push_back(g);
      it = params.groups.end() - 1;
    }
    it->parameters.push_back(std::move(parameter));
  }
  return params;
}

void AppendParameterBytes(std::vector<uint8_t>& out, const C3dParameters& params,
                          C3dProcessor proc) {
  auto put_entry = [&](const std::string& name, bool locked, int id,
                       const std::vector<uint8_t>& body, bool last) {
    const std::string n = name.substr(0, 127);  // names keep their case as read
    out.push_back(static_cast<uint8_t>(
        static_cast<int8_t>(locked ? -static_cast<int>(n.size()) : static_cast<int>(n.size()))));
    out.push_back(static_cast<uint8_t>(static_cast<int8_t>(id)));
    out.insert(out.end(), n.begin(), n.end());
    const size_t next = last ? 0 : body.size() + 2;
    if (next > 32767) {
      throw Error("C3D parameter '" + name + "': expected at most 32765 bytes of data, found " +
                  std::to_string(body.size()));
    }
    uint8_t off[2];
    StoreI16(off, static_cast<int16_t>(next), proc);
    out.insert(out.end(), off, off + 2);
    out.insert(out.end(), body.begin(), body.end());
  };
  auto description_bytes = [](const std::string& d, std::vector<uint8_t>& body) {
    const std::string s = d.substr(0, 255);
    body.push_back(static_cast<uint8_t>(s.size()));
    body.insert(body.end(), s.begin(), s.end());
  };
  size_t total = 0;
  for (const auto& g : params.groups) total += 1 + g.parameters.size();
  size_t written = 0;
  for (const auto& g : params.groups) {
    std::vector<uint8_t> body;
    description_bytes(g.description, body);
    put_entry(g.name, g.locked, -g.id, body, ++written == total);
  }
  for (const auto& g : params.groups) {
    for (const auto& prm : g.parameters) {
      std::vector<uint8_t> body;
      body.push_back(static_cast<uint8_t>(static_cast<int8_t>(prm.type)));
      body.push_back(static_cast<uint8_t>(prm.dims.size()));
      for (int d : prm.dims) body.push_back(static_cast<uint8_t>(d));
      const size_t count = prm.element_count();
      const size_t start = body.size();
      body.resize(start + count * prm.element_size());
      for (size_t i = 0; i < count; ++i) {
        if (prm.type == C3dType::kInt16) {
          int16_t v;
          std::memcpy(&v, &prm.bytes[2 * i], 2);
          StoreI16(&body[start + 2 * i], v, proc);
        } else if (prm.type == C3dType::kFloat) {
          float v;
          std::memcpy(&v, &prm.bytes[4 * i], 4);
          StoreFloat(&body[start + 4 * i], v, proc);
        } else {
          body[start + i] = prm.bytes[i];
        }
      }
      description_bytes(prm.description, body);
      put_entry(prm.name, prm.locked, g.id, body, ++written == total);
    }
  }
}

// ---- Helpers over parameters ----------------------------------------------------------------

double NumberOr(const C3dParameters& params, const char* group, const char* name, double fallback,
                size_t index = 0) {
  const C3dParameter* p = params.Find(group, name);
  if (p == nullptr) return fallback;
  const std::vector<double> v = p->AsNumbers();
  return index < v.size() ? v[index] : fallback;
}

// The first value of a count parameter, read as unsigned 16-bit; fallback if absent or empty.
uint32_t FirstUnsigned(const C3dParameters& params, const char* group, const char* name,
                       uint32_t fallback) {
  const C3dParameter* p = params.Find(group, name);
  if (p == nullptr) return fallback;
  const std::vector<uint32_t> v = p->AsUnsigned();
  return v.empty() ? fallback : v[0];
}

// A 32-bit count stored as two unsigned 16-bit words (Vicon's TRIAL:ACTUAL_*_FIELD).
std::optional<uint32_t> TwoWordField(const C3dParameters& params, const char* name) {
  const C3dParameter* p = params.Find("TRIAL", name);
  if (p == nullptr || p->type != C3dType::kInt16) return std::nullopt;
  const std::vector<uint32_t> w = p->AsUnsigned();
  if (w.size() < 2) return std::nullopt;
  return w[0] + (w[1] << 16);
}

std::vector<std::string> PointLabels(const C3dParameters& params, size_t count) {
  std::vector<std::string> labels;
  // Vicon: LABELS holds the first 255, LABELS2, LABELS3... the rest.
  for (int k = 1; labels.size() < count; ++k) {
    const C3dParameter* p =
        params.Find("POINT", k == 1 ? std::string("LABELS") : "LABELS" + std::to_string(k));
    if (p == nullptr) break;
    for (auto& s : p->AsStrings()) labels.push_back(s);
  }
  labels.resize(std::min(labels.size(), count));
  for (size_t i = labels.size(); i < count; ++i) labels.push_back("Point" + std::to_string(i + 1));
  return labels;
}

std::vector<Event> EventsFromParameters(const C3dParameters& params, double rate_hz,
                                        int64_t first_frame) {
  std::vector<Event> events;
  const C3dParameter* times = params.Find("EVENT", "TIMES");
  if (times == nullptr) return events;
  const std::vector<double> t = times->AsNumbers();
  size_t n = t.size() / 2;
  const double used = NumberOr(params, "EVENT", "USED", static_cast<double>(n));
  // Bounded before the cast (a NaN or a 1e30 from the file would be undefined behaviour).
  n = !(used >= 0) ? 0 : used < static_cast<double>(n) ? static_cast<size_t>(used) : n;
  auto strings = [&](const char* name) {
    const C3dParameter* p = params.Find("EVENT", name);
    return p ? p->AsStrings() : std::vector<std::string>{};
  };
  const auto labels = strings("LABELS");
  const auto contexts = strings("CONTEXTS");
  const auto descriptions = strings("DESCRIPTIONS");
  const auto subjects = strings("SUBJECTS");
  // C3D event times count from frame 1 at 0 s; ours from the take's first frame.
  const double t0 = rate_hz > 0 ? static_cast<double>(first_frame - 1) / rate_hz : 0.0;
  for (size_t i = 0; i < n; ++i) {
    Event e;
    e.kind = EventKind::kMark;
    e.time_s = t[2 * i] * 60.0 + t[2 * i + 1] - t0;
    if (i < labels.size()) e.label = labels[i];
    if (i < contexts.size()) e.context = contexts[i];
    if (i < descriptions.size()) e.description = descriptions[i];
    if (i < subjects.size()) e.subject = subjects[i];
    if (e.context == "Take" && e.label == "Start") e.kind = EventKind::kTakeStart;
    if (e.context == "Take" && e.label == "Stop") e.kind = EventKind::kTakeStop;
    events.push_back(e);
  }
  return events;
}

// Take start/stop travel as context "Take", label "Start"/"Stop" (how Vicon names its own).
std::string C3dEventLabel(const Event& e) {
  if (e.kind == EventKind::kTakeStart) return "Start";
  if (e.kind == EventKind::kTakeStop) return "Stop";
  return e.label;
}

void SetEventParameters(C3dParameters& params, const std::vector<Event>& events, double rate_hz,
                        int64_t first_frame) {
  if (events.empty()) {
    if (params.FindGroup("EVENT") != nullptr)
      params.Set("EVENT", C3dParameter::Int16s("USED", {0}));
    return;
  }
  const double t0 = rate_hz > 0 ? static_cast<double>(first_frame - 1) / rate_hz : 0.0;
  std::vector<float> times;
  std::vector<std::string> labels, contexts, descriptions, subjects;
  for (const Event& e : events) {
    const double t = e.time_s + t0;
    const double minutes = std::floor(t / 60.0);
    times.push_back(static_cast<float>(minutes));
    times.push_back(static_cast<float>(t - 60.0 * minutes));
    const bool take = e.kind == EventKind::kTakeStart || e.kind == EventKind::kTakeStop;
    const std::string context = take ? "Take" : e.context;
    labels.push_back(C3dEventLabel(e));
    contexts.push_back(context);
    descriptions.push_back(e.description);
    subjects.push_back(e.subject);
  }
  const int n = static_cast<int>(events.size());
  auto width_of = [&](const char* name) {
    const C3dParameter* p = params.Find("EVENT", name);
    return p && p->type == C3dType::kChar && !p->dims.empty() ? p->dims[0] : 0;
  };
  params.Set("EVENT", C3dParameter::Int16s("USED", {n}));
  params.Set("EVENT", C3dParameter::Floats("TIMES", times, {2, n}));
  params.Set("EVENT", C3dParameter::Strings("LABELS", labels, width_of("LABELS")));
  params.Set("EVENT", C3dParameter::Strings("CONTEXTS", contexts, width_of("CONTEXTS")));
  params.Set("EVENT",
             C3dParameter::Strings("DESCRIPTIONS", descriptions, width_of("DESCRIPTIONS")));
  params.Set("EVENT", C3dParameter::Strings("SUBJECTS", subjects, width_of("SUBJECTS")));
  // Per-event arrays whose count no longer matches would describe other events: drop them.
  if (const C3dGroup* g = params.FindGroup("EVENT")) {
    std::vector<std::string> stale;
    for (const auto& p : g->parameters) {
      if (!p.dims.empty() && p.type != C3dType::kChar && p.dims.back() != n &&
          !IEquals(p.name, "TIMES")) {
        stale.push_back(p.name);
      }
    }
    for (const auto& s : stale) params.Remove("EVENT", s);
  }
}

// ---- Data section decoding ------------------------------------------------------------------

// Interprets the fourth word of a point (spec: high byte camera mask, low byte residual in units
// of |POINT:SCALE|; a negative word marks an invalid point). facemo's own files carry the
// provenance flags in the mask byte of zero-residual (computed) points: see docs/formats/c3d.md.
//
// Integer files: the word is an int16, negative (sign bit set) when invalid. Floating-point files
// store the same word as a REAL: the specification says it is converted to an integer before its
// bytes are read, and a negative value marks an invalid point. So any value >= 0 is valid, also
// 32768 and above (camera bit 7: ezc3d writes 63488.0 = 0xF800 for measured points), and only
// its low 16 bits are the word; this is how ezc3d, BTK and the `c3d` package decide.
inline void DecodeResidualWord(float word, float residual_unit, bool facemo_flags, float* residual,
                               uint8_t* mask, uint8_t* flags) {
  if (!(word >= 0.0f && word < 4294967296.0f)) {  // negative, NaN or beyond any integer word
    *residual = -1.0f;
    *mask = 0;
    *flags = kSampleOccluded;
    return;
  }
  const int w = static_cast<int>(static_cast<uint32_t>(word) & 0xffffu);
  const int res = w & 0xff;
  *mask = static_cast<uint8_t>((w >> 8) & 0xff);
  *residual = static_cast<float>(res) * residual_unit;
  // The specification reserves a zero residual for computed (interpolated) points, but Vicon
  // Nexus (vicon-markers_analogs.c3d) and others write 0 for measured points too. So provenance
  // is read only from facemo's own files, which mark it explicitly (FACEMO:FLAGS_IN_MASK).
  if (res == 0 && facemo_flags) {
    *flags = *mask;  // filled | interpolated | spike (| occluded before filling)
    *mask = 0;
  } else {
    *flags = 0;  // measured
  }
}

// FACEMO:FLAGS_IN_MASK says the mask byte of every zero-residual sample holds SampleFlag bits. A
// file rewritten by another tool may keep the parameter while its samples no longer follow it (a
// tool that zeroes the residual bytes turns every camera mask into "flags"). So the flags are
// believed only when every such sample carries defined bits (1 | 2 | 4 | 8) that say how it was
// computed (filled, interpolated or a replaced spike); otherwise they are read as camera masks
// of measured samples, as in any other file, with a warning.
void CheckProvenanceFlags(C3dFile& file) {
  constexpr uint8_t kDefined = kSampleOccluded | kSampleFilled | kSampleInterpolated | kSampleSpike;
  constexpr uint8_t kComputed = kSampleFilled | kSampleInterpolated | kSampleSpike;
  MarkerTrajectories& p = file.points;
  size_t undefined = 0, uncomputed = 0, computed = 0;
  for (size_t s = 0; s < p.flags.size(); ++s) {
    if (p.residuals_mm[s] != 0.0f || p.flags[s] == 0) continue;  // measured, or mask 0
    if (p.flags[s] & ~kDefined)
      ++undefined;
    else if (!(p.flags[s] & kComputed))
      ++uncomputed;
    else
      ++computed;
  }
  if (undefined == 0 && uncomputed == 0) return;
  for (size_t s = 0; s < p.flags.size(); ++s) {
    if (p.residuals_mm[s] != 0.0f || p.flags[s] == 0) continue;
    p.camera_masks[s] = p.flags[s];
    p.flags[s] = 0;
  }
  file.warnings.push_back(
      "FACEMO:FLAGS_IN_MASK is set, but " + std::to_string(undefined + uncomputed) + " of " +
      std::to_string(undefined + uncomputed + computed) +
      " zero-residual samples carry mask bits that are no facemo provenance flags (the file "
      "was rewritten by another tool?): the masks are read as camera masks, every sample as "
      "measured");
}

// POINT:UNITS says the length unit of the coordinates (and residuals); facemo holds mm. "m" and
// "cm" are converted; an absent or empty one is taken as mm (what the specification's examples
// and every capture system here write); any other unit is kept as it is, with a warning.
void ConvertToMillimetres(const C3dParameters& params, C3dFile& file) {
  const C3dParameter* units = params.Find("POINT", "UNITS");
  if (units == nullptr || units->AsStrings().empty()) return;
  std::string u = units->AsStrings()[0];
  u.erase(u.find_last_not_of(' ') + 1);
  u.erase(0, u.find_first_not_of(' ') == std::string::npos ? u.size() : u.find_first_not_of(' '));
  std::transform(u.begin(), u.end(), u.begin(), [](unsigned char c) { return std::tolower(c); });
  double to_mm = 1;
  if (u == "m")
    to_mm = 1000;
  else if (u == "cm")
    to_mm = 10;
  else if (u != "mm" && !u.empty()) {
    file.warnings.push_back("POINT:UNITS '" + units->AsStrings()[0] +
                            "' is not mm, cm or m: the coordinates are kept as they are stored");
    return;
  }
  if (to_mm == 1) return;
  MarkerTrajectories& p = file.points;
  for (float& v : p.positions_mm) v = static_cast<float>(v * to_mm);
  for (float& r : p.residuals_mm)
    if (r > 0) r = static_cast<float>(r * to_mm);
}

// Returns how many points had a valid residual but non-finite coordinates (float files only):
// those are read as gaps, never passed on as numbers.
template <C3dProcessor kProc, bool kFloat>
int64_t DecodeFrames(const uint8_t* src, int64_t frames, int points, int analog_values,
                     float point_scale, float residual_unit, bool facemo_flags, float* pos,
                     float* residual, uint8_t* mask, uint8_t* flags, float* analog) {
  constexpr size_t kWord = kFloat ? 4 : 2;
  auto load = [](const uint8_t* p) -> float {
    if constexpr (kFloat) {
      return LoadFloat(p, kProc);
    } else {
      return static_cast<float>(LoadI16(p, kProc));
    }
  };
  int64_t nonfinite = 0;
  for (int64_t f = 0; f < frames; ++f) {
    for (int m = 0; m < points; ++m) {
      const float x = load(src), y = load(src + kWord), z = load(src + 2 * kWord);
      const float w = load(src + 3 * kWord);
      src += 4 * kWord;
      DecodeResidualWord(w, residual_unit, facemo_flags, residual, mask, flags);
      if (!SampleHasPosition(*flags)) {
        pos[0] = pos[1] = pos[2] = 0.0f;
      } else if constexpr (kFloat) {
        if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) {
          pos[0] = x;
          pos[1] = y;
          pos[2] = z;
        } else {
          ++nonfinite;
          pos[0] = pos[1] = pos[2] = 0.0f;
          *residual = -1.0f;
          *flags = kSampleOccluded;
        }
      } else {
        pos[0] = x * point_scale;
        pos[1] = y * point_scale;
        pos[2] = z * point_scale;
      }
      pos += 3;
      ++residual;
      ++mask;
      ++flags;
    }
    for (int a = 0; a < analog_values; ++a) {
      *analog++ = load(src);
      src += kWord;
    }
  }
  return nonfinite;
}

using DecodeFn = int64_t (*)(const uint8_t*, int64_t, int, int, float, float, bool, float*, float*,
                             uint8_t*, uint8_t*, float*);

DecodeFn PickDecoder(C3dProcessor proc, bool is_float) {
  switch (proc) {
    case C3dProcessor::kIntel:
      return is_float ? DecodeFrames<C3dProcessor::kIntel, true>
                      : DecodeFrames<C3dProcessor::kIntel, false>;
    case C3dProcessor::kDec:
      return is_float ? DecodeFrames<C3dProcessor::kDec, true>
                      : DecodeFrames<C3dProcessor::kDec, false>;
    case C3dProcessor::kMips:
      return is_float ? DecodeFrames<C3dProcessor::kMips, true>
                      : DecodeFrames<C3dProcessor::kMips, false>;
  }
  return nullptr;
}

bool ValidProcessorByte(uint8_t b) { return b >= 84 && b <= 86; }

// ---- The header block -----------------------------------------------------------------------

// The 512-byte header block as the specification lays it out; words are 16-bit and numbered
// from 1, as there. Byte 1 (the low byte of word 1) points at the parameter section, byte 2 is
// the key 0x50.
struct C3dHeader {
  uint8_t parameter_block = 2;                     // byte 1
  uint16_t point_count = 0;                        // word 2
  uint16_t analog_per_frame = 0;                   // word 3: analog channels x samples per frame
  uint16_t first_frame = 0;                        // word 4
  uint16_t last_frame = 0;                         // word 5
  uint16_t max_interpolation_gap = 0;              // word 6
  float scale = 0;                                 // words 7-8: negative for float data
  uint16_t data_start = 0;                         // word 9: the first block of the data section
  uint16_t analog_samples_per_frame = 0;           // word 10
  float frame_rate = 0;                            // words 11-12
  uint16_t label_key = 0;                          // word 150: 12345 for 4-character event labels
  uint16_t event_count = 0;                        // word 151
  float event_times_s[kHeaderEventCapacity] = {};  // words 153-188
  uint8_t event_displayed[kHeaderEventCapacity] = {};  // words 189-197, a byte each
  char event_labels[kHeaderEventCapacity][4] = {};     // words 199-234

  static constexpr uint16_t kFourCharLabels = 12345;
};

constexpr size_t kEventTimesByte = 304, kEventDisplayByte = 376, kEventLabelsByte = 396;

C3dHeader DecodeHeader(const uint8_t* b, C3dProcessor proc) {
  auto word = [&](int n) { return LoadU16(&b[2 * (n - 1)], proc); };
  auto real = [&](int n) { return LoadFloat(&b[2 * (n - 1)], proc); };
  C3dHeader h;
  h.parameter_block = b[0];
  h.point_count = word(2);
  h.analog_per_frame = word(3);
  h.first_frame = word(4);
  h.last_frame = word(5);
  h.max_interpolation_gap = word(6);
  h.scale = real(7);
  h.data_start = word(9);
  h.analog_samples_per_frame = word(10);
  h.frame_rate = real(11);
  h.label_key = word(150);
  h.event_count = word(151);
  for (int i = 0; i < kHeaderEventCapacity; ++i) {
    h.event_times_s[i] = LoadFloat(&b[kEventTimesByte + 4 * i], proc);
    h.event_displayed[i] = b[kEventDisplayByte + i];
    std::memcpy(h.event_labels[i], &b[kEventLabelsByte + 4 * i], 4);
  }
  return h;
}

// b: a zeroed block of kBlock bytes.
void EncodeHeader(const C3dHeader& h, C3dProcessor proc, uint8_t* b) {
  auto put_word = [&](int n, uint16_t v) { StoreU16(&b[2 * (n - 1)], v, proc); };
  auto put_real = [&](int n, float v) { StoreFloat(&b[2 * (n - 1)], v, proc); };
  b[0] = h.parameter_block;
  b[1] = kParameterKey;
  put_word(2, h.point_count);
  put_word(3, h.analog_per_frame);
  put_word(4, h.first_frame);
  put_word(5, h.last_frame);
  put_word(6, h.max_interpolation_gap);
  put_real(7, h.scale);
  put_word(9, h.data_start);
  put_word(10, h.analog_samples_per_frame);
  put_real(11, h.frame_rate);
  put_word(150, h.label_key);
  put_word(151, h.event_count);
  for (int i = 0; i < kHeaderEventCapacity; ++i) {
    StoreFloat(&b[kEventTimesByte + 4 * i], h.event_times_s[i], proc);
    b[kEventDisplayByte + i] = h.event_displayed[i];
    std::memcpy(&b[kEventLabelsByte + 4 * i], h.event_labels[i], 4);
  }
}

}  // namespace

// ---- Public types ---------------------------------------------------------------------------

const char* C3dProcessorName(C3dProcessor p) {
  switch (p) {
    case C3dProcessor::kIntel:
      return "Intel";
    case C3dProcessor::kDec:
      return "DEC";
    case C3dProcessor::kMips:
      return "SGI/MIPS";
  }
  return "?";
}

size_t C3dParameter::element_count() const {
  size_t n = 1;
  for (int d : dims) n *= static_cast<size_t>(d);
  return n;
}

std::vector<double> C3dParameter::AsNumbers() const {
  std::vector<double> out;
  const size_t n = std::min(element_count(), bytes.size() / element_size());
  out.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    switch (type) {
      case C3dType::kChar:
        return {};
      case C3dType::kByte:
        out.push_back(static_cast<int8_t>(bytes[i]));
        break;
      case C3dType::kInt16: {
        int16_t v;
        std::memcpy(&v, &bytes[2 * i], 2);
        out.push_back(v);
        break;
      }
      case C3dType::kFloat: {
        float v;
        std::memcpy(&v, &bytes[4 * i], 4);
        out.push_back(v);
        break;
      }
    }
  }
  return out;
}

std::vector<uint32_t> C3dParameter::AsUnsigned() const {
  std::vector<uint32_t> out;
  if (type == C3dType::kInt16) {
    for (size_t i = 0; 2 * i + 1 < bytes.size(); ++i) {
      uint16_t v;
      std::memcpy(&v, &bytes[2 * i], 2);
      out.push_back(v);
    }
  } else if (type == C3dType::kByte) {
    for (uint8_t b : bytes) out.push_back(b);
  } else {
    // Floats from the file clamped into the type (a cast out of range is undefined behaviour);
    // callers bound what a count may be by what the file holds.
    for (double d : AsNumbers())
      out.push_back(!(d > 0)                  ? 0u
                    : d >= double(UINT32_MAX) ? UINT32_MAX
                                              : static_cast<uint32_t>(d));
  }
  return out;
}

std::vector<std::string> C3dParameter::AsStrings() const {
  if (type != C3dType::kChar) return {};
  if (dims.empty()) return {TrimRight(std::string(bytes.begin(), bytes.end()))};
  const size_t width = static_cast<size_t>(dims[0]);
  std::vector<std::string> out;
  if (width == 0) return out;
  for (size_t start = 0; start + width <= bytes.size(); start += width) {
    out.push_back(TrimRight(std::string(bytes.begin() + static_cast<long>(start),
                                        bytes.begin() + static_cast<long>(start + width))));
  }
  return out;
}

C3dParameter C3dParameter::Int16s(std::string name, const std::vector<int>& values,
                                  std::vector<int> dims) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kInt16;
  p.dims = dims.empty() && values.size() != 1 ? std::vector<int>{static_cast<int>(values.size())}
                                              : std::move(dims);
  p.bytes.resize(values.size() * 2);
  for (size_t i = 0; i < values.size(); ++i) {
    const int16_t v = static_cast<int16_t>(values[i]);
    std::memcpy(&p.bytes[2 * i], &v, 2);
  }
  return p;
}

C3dParameter C3dParameter::Floats(std::string name, const std::vector<float>& values,
                                  std::vector<int> dims) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kFloat;
  p.dims = dims.empty() && values.size() != 1 ? std::vector<int>{static_cast<int>(values.size())}
                                              : std::move(dims);
  p.bytes.resize(values.size() * 4);
  std::memcpy(p.bytes.data(), values.data(), p.bytes.size());
  return p;
}

C3dParameter C3dParameter::Strings(std::string name, const std::vector<std::string>& values,
                                   int width) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = C3dType::kChar;
  size_t w = static_cast<size_t>(std::max(width, 1));
  for (const auto& s : values) w = std::max(w, s.size());
  w = std::min<size_t>(w, 255);
  p.dims = {static_cast<int>(w), static_cast<int>(values.size())};
  p.bytes.assign(w * values.size(), ' ');
  for (size_t i = 0; i < values.size(); ++i) {
    std::memcpy(&p.bytes[i * w], values[i].data(), std::min(w, values[i].size()));
  }
  return p;
}

const C3dParameter* C3dGroup::Find(const std::string& parameter) const {
  for (const auto& p : parameters) {
    if (IEquals(p.name, parameter)) return &p;
  }
  return nullptr;
}

const C3dGroup* C3dParameters::FindGroup(const std::string& group) const {
  for (const auto& g : groups) {
    if (IEquals(g.name, group)) return &g;
  }
  return nullptr;
}

const C3dParameter* C3dParameters::Find(const std::string& group,
                                        const std::string& parameter) const {
  const C3dGroup* g = FindGroup(group);
  return g ? g->Find(parameter) : nullptr;
}

void C3dParameters::Set(const std::string& group, C3dParameter parameter) {
  auto it = std::find_if(groups.begin(), groups.end(),
                         [&](const C3dGroup& g) { return IEquals(g.name, group); });
  if (it == groups.end()) {
    C3dGroup g;
    int id = 1;
    for (const auto& existing : groups) id = std::max(id, existing.id + 1);
    g.id = id;
    g.name = Upper(group);
    groups.push_back(g);
    it = groups.end() - 1;
  }
  for (auto& p : it->parameters) {
    if (IEquals(p.name, parameter.name)) {
      parameter.description = parameter.description.empty() ? p.description : parameter.description;
      parameter.locked = p.locked;
      parameter.name = p.name;
      p = std::move(parameter);
      return;
    }
  }
  it->parameters.push_back(std::move(parameter));
}

void C3dParameters::Remove(const std::string& group, const std::string& parameter) {
  for (auto& g : groups) {
    if (!IEquals(g.name, group)) continue;
    std::erase_if(g.parameters, [&](const C3dParameter& p) { return IEquals(p.name, parameter); });
  }
}

// ---- Reading --------------------------------------------------------------------------------

namespace {
C3dFile ReadC3dFrom(InFile& in, const C3dReadOptions& options);
}  // namespace

C3dFile ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options) {
  InFile in(path);
  return ReadC3dFrom(in, options);
}

C3dFile ReadC3dBytes(std::span<const uint8_t> bytes, const std::string& name,
                     const C3dReadOptions& options) {
  InFile in(bytes, name);
  return ReadC3dFrom(in, options);
}

namespace {

// The parameter section's first block: header byte 1 points at it. Quirk: some writers leave a
// wrong pointer; then the first block that starts with a valid parameter-section header is
// taken. `ph` receives the section's 4-byte header.
uint64_t LocateParameterSection(InFile& in, uint8_t pointer, uint8_t (&ph)[4],
                                std::vector<std::string>& warnings) {
  const uint64_t block_count = in.size() / kBlock;
  auto param_header_ok = [&](uint64_t block) {
    if (block < 2 || block > block_count) return false;
    in.ReadAt((block - 1) * kBlock, ph, 4, "parameter section header");
    return ValidProcessorByte(ph[3]) && ph[2] > 0;
  };
  if (param_header_ok(pointer)) return pointer;
  uint64_t found = 0;
  for (uint64_t b = 2; b <= std::min<uint64_t>(block_count, 64) && found == 0; ++b) {
    if (param_header_ok(b) && ph[1] == kParameterKey) found = b;
  }
  if (found == 0) {
    throw Error(in.path() +
                ": header word 1: expected the block of a parameter section (processor "
                "type 84, 85 or 86), found block " +
                std::to_string(pointer) + " and no parameter section in the first 64 blocks");
  }
  warnings.push_back("header points at parameter block " + std::to_string(pointer) +
                     ", found the parameter section at block " + std::to_string(found));
  param_header_ok(found);
  return found;
}

// The parameter section spans the blocks between its start and the data. Quirks: the block
// count in the section header can be too small (BTK's parameterOverflow.c3d: the parameters
// run on past it) or too large (dec-first-frame-zero.c3d announces 8 blocks before data at
// block 5); the data start decides when it lies after the section start. Returns the blocks.
uint64_t ParameterSectionBlocks(uint64_t param_block, uint64_t announced, uint64_t data_start,
                                uint64_t block_count, std::vector<std::string>& warnings) {
  uint64_t param_blocks = announced;
  if (data_start > param_block && data_start - param_block != param_blocks) {
    warnings.push_back("parameter section header announces " + std::to_string(param_blocks) +
                       " blocks, the data starts " + std::to_string(data_start - param_block) +
                       " blocks after it; the latter is used");
    param_blocks = data_start - param_block;
  }
  if (param_block - 1 + param_blocks > block_count) {
    warnings.push_back("parameter section announces " + std::to_string(param_blocks) +
                       " blocks, the file holds " + std::to_string(block_count - param_block + 1));
    param_blocks = block_count - param_block + 1;
  }
  return param_blocks;
}

// Where the data section's numbers sit. Parameters are authoritative where present; the header
// is the fallback.
struct DataLayout {
  uint32_t point_count = 0;
  double rate_hz = 0;
  int64_t first_frame = 0;
  int64_t frames = 0;
  uint32_t channels = 0;
  uint32_t samples_per_frame = 0;
  uint64_t data_start = 0;  // block
};

// Analog layout. Header word 3 is channels x samples per frame.
void ResolveAnalogLayout(const C3dHeader& h, const C3dParameters& params, const std::string& name,
                         DataLayout& layout, std::vector<std::string>& warnings) {
  const C3dParameter* analog_used = params.Find("ANALOG", "USED");
  uint32_t channels = FirstUnsigned(params, "ANALOG", "USED", 0);
  if (channels > 65535)
    throw Error(name + ": ANALOG:USED: expected at most 65535 channels, found " +
                std::to_string(channels));
  uint32_t samples_per_frame = h.analog_samples_per_frame;
  const double analog_rate = NumberOr(params, "ANALOG", "RATE", 0.0);
  const double rate = layout.rate_hz;
  if (samples_per_frame == 0 && channels > 0 && rate > 0 && analog_rate > 0) {
    const double ratio = analog_rate / rate;  // bounded before rounding: the file may say 1e30
    samples_per_frame = ratio < 65535 ? static_cast<uint32_t>(std::lround(ratio)) : 65535u;
  }
  const uint32_t header_analog_per_frame = h.analog_per_frame;
  if (analog_used == nullptr && samples_per_frame > 0) {
    channels = header_analog_per_frame / samples_per_frame;
  }
  if (channels * samples_per_frame != header_analog_per_frame && header_analog_per_frame != 0) {
    warnings.push_back("header word 3 says " + std::to_string(header_analog_per_frame) +
                       " analog values per frame, ANALOG:USED x samples per frame gives " +
                       std::to_string(channels * samples_per_frame) + "; the header is used");
    if (samples_per_frame > 0 && header_analog_per_frame % samples_per_frame == 0) {
      channels = header_analog_per_frame / samples_per_frame;
    } else {
      samples_per_frame = header_analog_per_frame;
      channels = 1;
    }
  }
  if (channels == 0) samples_per_frame = 0;
  layout.channels = channels;
  layout.samples_per_frame = samples_per_frame;
}

// The layout, and out.point_scale and out.max_interpolation_gap. param_end: the first block
// after the parameter section.
DataLayout ResolveLayout(const C3dHeader& h, const C3dParameters& params, const std::string& name,
                         uint64_t param_end, C3dFile& out) {
  DataLayout layout;
  out.max_interpolation_gap = h.max_interpolation_gap;
  layout.point_count = FirstUnsigned(params, "POINT", "USED", h.point_count);
  // The counts are 16-bit unsigned in the specification; a larger one (a float parameter of
  // 1e14) is refused before anything is allocated for it.
  if (layout.point_count > 65535)
    throw Error(name + ": POINT:USED: expected at most 65535 points, found " +
                std::to_string(layout.point_count));
  out.point_scale = NumberOr(params, "POINT", "SCALE", h.scale);
  if (out.point_scale == 0.0) out.point_scale = h.scale != 0.0f ? h.scale : -1.0;
  layout.rate_hz = NumberOr(params, "POINT", "RATE", h.frame_rate);
  if (!(layout.rate_hz > 0.0)) layout.rate_hz = h.frame_rate;

  int64_t first = h.first_frame;
  int64_t last = h.last_frame;
  if (auto start = TwoWordField(params, "ACTUAL_START_FIELD")) first = *start;
  if (auto end = TwoWordField(params, "ACTUAL_END_FIELD")) last = *end;
  layout.first_frame = first;
  layout.frames = last >= first ? last - first + 1 : 0;
  if (h.first_frame == 0 && h.last_frame == 0) layout.frames = 0;
  ResolveAnalogLayout(h, params, name, layout, out.warnings);

  // Data section start: header word 9 (POINT:DATA_START should agree; a mismatch is reported).
  layout.data_start = h.data_start;
  if (params.Find("POINT", "DATA_START") != nullptr) {
    const uint32_t v = FirstUnsigned(params, "POINT", "DATA_START", 0);
    if (v != layout.data_start && v > 0) {
      out.warnings.push_back("POINT:DATA_START (" + std::to_string(v) +
                             ") differs from header word 9 (" + std::to_string(layout.data_start) +
                             "); the header is used");
    }
  }
  if (layout.data_start < param_end && layout.frames > 0) {
    throw Error(name +
                ": header word 9: expected the data to start after the parameter section "
                "(block " +
                std::to_string(param_end) + " or later), found block " +
                std::to_string(layout.data_start));
  }
  return layout;
}

// The header event block: up to 18 events with 4-character labels, times from the first frame.
std::vector<Event> HeaderEvents(const C3dHeader& h, int64_t first, double rate) {
  std::vector<Event> events;
  const int n = std::min<int>(h.event_count, kHeaderEventCapacity);
  for (int i = 0; i < n; ++i) {
    Event e;
    e.time_s = h.event_times_s[i] - (first - 1) / (rate > 0 ? rate : 1.0);
    e.label = TrimRight(std::string(h.event_labels[i], 4));
    events.push_back(e);
  }
  return events;
}

// The bytes of one frame, and the frames the file holds of those the layout describes (fewer
// only with allow_truncated, reported).
int64_t FramesInFile(const InFile& in, const DataLayout& layout, uint64_t frame_bytes,
                     const C3dReadOptions& options, std::vector<std::string>& warnings) {
  const uint64_t data_offset = layout.data_start > 0 ? (layout.data_start - 1) * kBlock : 0;
  const uint64_t available = in.size() > data_offset ? in.size() - data_offset : 0;
  if (frame_bytes == 0 || static_cast<uint64_t>(layout.frames) * frame_bytes <= available)
    return layout.frames;
  const int64_t complete = static_cast<int64_t>(available / frame_bytes);
  const std::string msg = "data section: header and parameters describe " +
                          std::to_string(layout.frames) + " frames of " +
                          std::to_string(frame_bytes) + " bytes, the file holds " +
                          std::to_string(complete) + " complete frames";
  if (!options.allow_truncated) throw Error(in.path() + ": " + msg + " (file truncated?)");
  warnings.push_back(msg + "; the complete frames are kept");
  return complete;
}

// The data section into out.points and out.analog_raw, streamed through a bounded buffer: peak
// memory stays near the decoded arrays.
void ReadDataSection(InFile& in, const DataLayout& layout, uint64_t frame_bytes, C3dFile& out) {
  const int64_t frames = layout.frames;
  const size_t pts = layout.point_count;
  const size_t analog_per_frame = static_cast<size_t>(layout.channels) * layout.samples_per_frame;
  out.points.Resize(frames);
  out.analog_raw.assign(static_cast<size_t>(frames) * analog_per_frame, 0.0f);
  const bool is_float = out.point_scale < 0.0;
  const bool facemo_flags = NumberOr(out.parameters, "FACEMO", "FLAGS_IN_MASK", 0.0) == 1.0;
  const float residual_unit = static_cast<float>(std::fabs(out.point_scale));
  const DecodeFn decode = PickDecoder(out.processor, is_float);
  const int64_t chunk_frames =
      frame_bytes > 0 ? std::max<int64_t>(1, static_cast<int64_t>((8u << 20) / frame_bytes)) : 0;
  std::vector<uint8_t> buffer(static_cast<size_t>(std::min<int64_t>(chunk_frames, frames)) *
                              frame_bytes);
  in.Seek(layout.data_start > 0 ? (layout.data_start - 1) * kBlock : 0);
  int64_t nonfinite = 0;
  for (int64_t f0 = 0; f0 < frames && frame_bytes > 0; f0 += chunk_frames) {
    const int64_t n = std::min(chunk_frames, frames - f0);
    in.ReadNext(buffer.data(), static_cast<size_t>(n) * frame_bytes, "data section");
    const size_t s = static_cast<size_t>(f0) * pts;
    nonfinite += decode(buffer.data(), n, static_cast<int>(pts), static_cast<int>(analog_per_frame),
                        static_cast<float>(out.point_scale), residual_unit, facemo_flags,
                        out.points.positions_mm.data() + 3 * s, out.points.residuals_mm.data() + s,
                        out.points.camera_masks.data() + s, out.points.flags.data() + s,
                        out.analog_raw.data() + static_cast<size_t>(f0) * analog_per_frame);
  }
  if (nonfinite > 0) {
    out.warnings.push_back(std::to_string(nonfinite) +
                           " points with a valid residual but non-finite coordinates (NaN or "
                           "infinite) are read as gaps");
  }
  if (facemo_flags) CheckProvenanceFlags(out);
  ConvertToMillimetres(out.parameters, out);
  // ANALOG:FORMAT "UNSIGNED": int16 words hold unsigned values.
  if (const C3dParameter* fmt = out.parameters.Find("ANALOG", "FORMAT");
      fmt && !is_float && !fmt->AsStrings().empty() && IEquals(fmt->AsStrings()[0], "UNSIGNED")) {
    for (float& v : out.analog_raw) {
      if (v < 0) v += 65536.0f;
    }
  }
}

C3dFile ReadC3dFrom(InFile& in, const C3dReadOptions& options) {
  const std::string& name = in.path();
  C3dFile out;
  if (in.size() < kBlock) {
    throw Error(name + ": header: expected a 512-byte C3D header, found a " +
                std::to_string(in.size()) + "-byte file");
  }
  uint8_t raw_header[kBlock];
  in.ReadAt(0, raw_header, kBlock, "header");
  if (raw_header[1] != kParameterKey) {
    throw Error(name + ": header byte 2: expected the C3D key 0x50, found 0x" + [&] {
      char b[8];
      std::snprintf(b, sizeof b, "%02x", raw_header[1]);
      return std::string(b);
    }() + " (not a C3D file)");
  }
  // The parameter section says the processor type, which the header's numbers are encoded in.
  uint8_t ph[4] = {0, 0, 0, 0};
  const uint64_t param_block = LocateParameterSection(in, raw_header[0], ph, out.warnings);
  out.processor = static_cast<C3dProcessor>(ph[3]);
  const C3dHeader header = DecodeHeader(raw_header, out.processor);
  const uint64_t param_blocks = ParameterSectionBlocks(param_block, ph[2], header.data_start,
                                                       in.size() / kBlock, out.warnings);
  std::vector<uint8_t> section(param_blocks * kBlock);
  in.ReadAt((param_block - 1) * kBlock, section.data(), section.size(), "parameter section");
  out.parameters = WithContext(name + ": parameter section", [&] {
    return ParseParameters(section, out.processor, name, out.warnings);
  });
  const C3dParameters& params = out.parameters;

  DataLayout layout = ResolveLayout(header, params, name, param_block + param_blocks, out);
  out.analog_channel_count = static_cast<int>(layout.channels);
  out.analog_samples_per_frame = static_cast<int>(layout.samples_per_frame);
  out.points.labels = PointLabels(params, layout.point_count);
  out.points.rate_hz = layout.rate_hz;
  out.points.first_frame = layout.first_frame;
  out.events = EventsFromParameters(params, layout.rate_hz, layout.first_frame);
  if (out.events.empty() && params.Find("EVENT", "TIMES") == nullptr &&
      header.label_key == C3dHeader::kFourCharLabels) {
    out.events = HeaderEvents(header, layout.first_frame, layout.rate_hz);
  }

  // Bound every allocation by what the file holds.
  const uint64_t word_bytes = out.point_scale < 0.0 ? 4 : 2;
  const uint64_t frame_bytes = (static_cast<uint64_t>(layout.point_count) * 4 +
                                static_cast<uint64_t>(layout.channels) * layout.samples_per_frame) *
                               word_bytes;
  layout.frames = FramesInFile(in, layout, frame_bytes, options, out.warnings);
  if (!options.read_data) {
    out.points.frame_count = layout.frames;
    return out;
  }
  ReadDataSection(in, layout, frame_bytes, out);
  return out;
}

}  // namespace

AnalogChannels DecodeAnalog(const C3dFile& file) {
  AnalogChannels a;
  const size_t channels = static_cast<size_t>(file.analog_channel_count);
  const C3dParameters& params = file.parameters;
  a.rate_hz = file.points.rate_hz * file.analog_samples_per_frame;
  a.sample_count = channels ? static_cast<int64_t>(file.analog_raw.size() / channels) : 0;
  const C3dParameter* labels = params.Find("ANALOG", "LABELS");
  const C3dParameter* units = params.Find("ANALOG", "UNITS");
  std::vector<std::string> l = labels ? labels->AsStrings() : std::vector<std::string>{};
  std::vector<std::string> u = units ? units->AsStrings() : std::vector<std::string>{};
  const double gen_scale = NumberOr(params, "ANALOG", "GEN_SCALE", 1.0);
  // ANALOG:FORMAT "UNSIGNED": the samples are unsigned counts, and so are the offsets stored
  // beside them in 16-bit words (-32768 in the parameter's int16 is the offset 32768), as the
  // specification's unsigned storage and ezc3d and BTK read them.
  const C3dParameter* fmt = params.Find("ANALOG", "FORMAT");
  const bool unsigned_format =
      fmt && !fmt->AsStrings().empty() && IEquals(fmt->AsStrings()[0], "UNSIGNED");
  const C3dParameter* offsets = params.Find("ANALOG", "OFFSET");
  const std::vector<uint32_t> unsigned_offsets =
      unsigned_format && offsets && offsets->type == C3dType::kInt16 ? offsets->AsUnsigned()
                                                                     : std::vector<uint32_t>{};
  std::vector<double> scale(channels), offset(channels);
  for (size_t c = 0; c < channels; ++c) {
    a.labels.push_back(c < l.size() ? l[c] : "Analog" + std::to_string(c + 1));
    a.units.push_back(c < u.size() ? u[c] : "");
    scale[c] = NumberOr(params, "ANALOG", "SCALE", 1.0, c) * gen_scale;
    offset[c] = c < unsigned_offsets.size() ? unsigned_offsets[c]
                                            : NumberOr(params, "ANALOG", "OFFSET", 0.0, c);
  }
  a.values.resize(file.analog_raw.size());
  for (size_t i = 0; i < a.values.size(); ++i) {
    const size_t c = i % channels;
    a.values[i] = static_cast<float>((file.analog_raw[i] - offset[c]) * scale[c]);
  }
  return a;
}

// ---- Writing --------------------------------------------------------------------------------

namespace {

void CheckWritable(const std::filesystem::path& path, const C3dFile& file) {
  const MarkerTrajectories& pts = file.points;
  pts.Validate(path.string() + ": points");
  const size_t points = pts.labels.size();
  const size_t channels = static_cast<size_t>(file.analog_channel_count);
  const size_t spf = channels ? static_cast<size_t>(file.analog_samples_per_frame) : 0;
  const int64_t frames = pts.frame_count;
  if (file.analog_raw.size() != static_cast<size_t>(frames) * channels * spf) {
    ThrowFieldError(path.string(), "analog_raw",
                    std::to_string(static_cast<size_t>(frames) * channels * spf) + " samples",
                    std::to_string(file.analog_raw.size()));
  }
  if (points > 65535)
    ThrowFieldError(path.string(), "points", "at most 65535", std::to_string(points));
  if (pts.first_frame < 0 && frames > 0) {
    ThrowFieldError(path.string(), "first_frame", ">= 0 (C3D counts frames from 1; 0 is seen)",
                    std::to_string(pts.first_frame));
  }
}

// The coordinate scale (the residual unit too; for integer data also the coordinates' unit),
// and whether any sample carries facemo's provenance flags.
struct PointScale {
  double scale = 1;
  bool any_flags = false;
};

PointScale ChoosePointScale(const MarkerTrajectories& pts, double file_scale, bool float_data) {
  float max_abs = 0.0f, max_res = 0.0f;
  PointScale out;
  for (size_t i = 0; i < pts.flags.size(); ++i) {
    if (!SampleHasPosition(pts.flags[i])) continue;
    for (int k = 0; k < 3; ++k) max_abs = std::max(max_abs, std::fabs(pts.positions_mm[3 * i + k]));
    max_res = std::max(max_res, pts.residuals_mm[i]);
    out.any_flags =
        out.any_flags || (pts.flags[i] & (kSampleFilled | kSampleInterpolated | kSampleSpike));
  }
  double scale = std::fabs(file_scale);
  if (!float_data) {
    // Keep the file's scale when every coordinate fits in int16 with it; else fit the data.
    if (scale == 0.0 || max_abs / scale > 32767.0) scale = std::max(max_abs / 32000.0, 1e-4);
  } else if (scale == 0.0 || max_res / scale > 255.0) {
    scale = std::max(max_res / 255.0, 0.01);
  }
  out.scale = scale;
  return out;
}

// POINT:LABELS, and LABELS2, LABELS3... for the labels past each 255 (stale ones removed).
void SetPointLabels(C3dParameters& params, const std::vector<std::string>& labels) {
  const size_t points = labels.size();
  std::vector<std::string> head(labels.begin(),
                                labels.begin() + static_cast<long>(std::min<size_t>(points, 255)));
  const C3dParameter* old = params.Find("POINT", "LABELS");
  const int width = old && old->type == C3dType::kChar && !old->dims.empty() ? old->dims[0] : 0;
  params.Set("POINT", C3dParameter::Strings("LABELS", head, width));
  for (size_t k = 2, start = 255;
       start < points || params.Find("POINT", "LABELS" + std::to_string(k)); ++k, start += 255) {
    if (start >= points) {
      params.Remove("POINT", "LABELS" + std::to_string(k));
      continue;
    }
    std::vector<std::string> part(
        labels.begin() + static_cast<long>(start),
        labels.begin() + static_cast<long>(std::min(points, start + 255)));
    params.Set("POINT", C3dParameter::Strings("LABELS" + std::to_string(k), part, width));
  }
}

// The file's parameters with the groups the data section's layout needs set from the data.
C3dParameters WriterParameters(const C3dFile& file, float signed_scale, bool any_flags) {
  const MarkerTrajectories& pts = file.points;
  const size_t points = pts.labels.size();
  const size_t channels = static_cast<size_t>(file.analog_channel_count);
  const size_t spf = channels ? static_cast<size_t>(file.analog_samples_per_frame) : 0;
  const int64_t frames = pts.frame_count;
  C3dParameters params = file.parameters;
  params.Set("POINT",
             C3dParameter::Int16s("USED", {static_cast<int>(static_cast<int16_t>(points))}));
  params.Set("POINT", C3dParameter::Floats("SCALE", {signed_scale}));
  params.Set("POINT", C3dParameter::Floats("RATE", {static_cast<float>(pts.rate_hz)}));
  params.Set("POINT", C3dParameter::Int16s("FRAMES", {static_cast<int>(static_cast<int16_t>(
                                                         std::min<int64_t>(frames, 65535)))}));
  SetPointLabels(params, pts.labels);
  // The coordinates are mm, whatever the file read had; every point has a description (blank
  // unless the file had them), as readers of the specification expect.
  params.Set("POINT", C3dParameter::Strings("UNITS", {"mm"}));
  if (params.Find("POINT", "DESCRIPTIONS") == nullptr)
    params.Set("POINT",
               C3dParameter::Strings(
                   "DESCRIPTIONS", std::vector<std::string>(std::min<size_t>(points, 255), ""), 1));
  // The ANALOG group always, with no channel too (USED 0): readers look for ANALOG:RATE.
  params.Set("ANALOG",
             C3dParameter::Int16s("USED", {static_cast<int>(static_cast<int16_t>(channels))}));
  params.Set("ANALOG",
             C3dParameter::Floats(
                 "RATE", {static_cast<float>(pts.rate_hz *
                                             static_cast<double>(std::max<size_t>(spf, 1)))}));
  const int64_t last = pts.first_frame + frames - 1;
  if (last > 65535 || params.Find("TRIAL", "ACTUAL_START_FIELD") != nullptr) {
    auto two_words = [](int64_t v) {
      const uint32_t u = static_cast<uint32_t>(v);
      return std::vector<int>{static_cast<int16_t>(u & 0xffff), static_cast<int16_t>(u >> 16)};
    };
    params.Set("TRIAL",
               C3dParameter::Int16s("ACTUAL_START_FIELD", two_words(pts.first_frame), {2}));
    params.Set("TRIAL", C3dParameter::Int16s("ACTUAL_END_FIELD",
                                             two_words(std::max<int64_t>(last, 0)), {2}));
  }
  SetEventParameters(params, file.events, pts.rate_hz, pts.first_frame);
  if (any_flags || params.Find("FACEMO", "FLAGS_IN_MASK") != nullptr) {
    params.Set("FACEMO", C3dParameter::Int16s("FLAGS_IN_MASK", {1}));
  }
  return params;
}

// The parameter section in whole blocks, after POINT:DATA_START is set to the block after it
// (the section's size does not depend on that value). Returns the data start block.
size_t EncodeParameterSection(C3dParameters& params, C3dProcessor proc,
                              const std::filesystem::path& path, std::vector<uint8_t>& bytes) {
  params.Set("POINT", C3dParameter::Int16s("DATA_START", {0}));
  bytes.assign(4, 0);
  AppendParameterBytes(bytes, params, proc);
  const size_t param_blocks = (bytes.size() + kBlock - 1) / kBlock;
  if (param_blocks > 255) {
    throw Error(path.string() + ": parameter section: expected at most 255 blocks, needs " +
                std::to_string(param_blocks));
  }
  const size_t data_start = 2 + param_blocks;
  if (data_start > 65535) throw Error(path.string() + ": data start block exceeds 65535");
  params.Set("POINT", C3dParameter::Int16s("DATA_START",
                                           {static_cast<int>(static_cast<int16_t>(data_start))}));
  bytes.assign(4, 0);
  AppendParameterBytes(bytes, params, proc);
  bytes[0] = 1;
  bytes[1] = kParameterKey;
  bytes[2] = static_cast<uint8_t>(param_blocks);
  bytes[3] = static_cast<uint8_t>(proc);
  bytes.resize(param_blocks * kBlock, 0);
  return data_start;
}

C3dHeader WriterHeader(const C3dFile& file, float signed_scale, size_t data_start) {
  const MarkerTrajectories& pts = file.points;
  const size_t channels = static_cast<size_t>(file.analog_channel_count);
  const size_t spf = channels ? static_cast<size_t>(file.analog_samples_per_frame) : 0;
  const int64_t last = pts.first_frame + pts.frame_count - 1;
  C3dHeader h;
  h.parameter_block = 2;
  h.point_count = static_cast<uint16_t>(pts.labels.size());
  h.analog_per_frame = static_cast<uint16_t>(channels * spf);
  h.first_frame = static_cast<uint16_t>(std::clamp<int64_t>(pts.first_frame, 0, 65535));
  h.last_frame = static_cast<uint16_t>(std::clamp<int64_t>(last, 0, 65535));
  h.max_interpolation_gap = static_cast<uint16_t>(file.max_interpolation_gap);
  h.scale = signed_scale;
  h.data_start = static_cast<uint16_t>(data_start);
  h.analog_samples_per_frame = static_cast<uint16_t>(spf);
  h.frame_rate = static_cast<float>(pts.rate_hz);
  h.label_key = C3dHeader::kFourCharLabels;
  const int n = std::min<int>(static_cast<int>(file.events.size()), kHeaderEventCapacity);
  h.event_count = static_cast<uint16_t>(n);
  for (int i = 0; i < n; ++i) {
    const Event& e = file.events[static_cast<size_t>(i)];
    h.event_times_s[i] = static_cast<float>(e.time_s + (pts.first_frame - 1) / pts.rate_hz);
    h.event_displayed[i] = 1;
    std::string label = C3dEventLabel(e).substr(0, 4);
    label.resize(4, ' ');
    std::memcpy(h.event_labels[i], label.data(), 4);
  }
  return h;
}

// The data section, frame after frame through a bounded buffer, padded to whole blocks.
void WriteDataSection(AtomicFile& out, const C3dFile& file, const C3dParameters& params,
                      double scale, const C3dWriteOptions& options) {
  const MarkerTrajectories& pts = file.points;
  const C3dProcessor proc = options.processor;
  const size_t points = pts.labels.size();
  const size_t channels = static_cast<size_t>(file.analog_channel_count);
  const size_t spf = channels ? static_cast<size_t>(file.analog_samples_per_frame) : 0;
  const int64_t frames = pts.frame_count;
  const bool write_flags = params.Find("FACEMO", "FLAGS_IN_MASK") != nullptr;
  const float residual_unit = static_cast<float>(scale);
  const size_t word_bytes = options.float_data ? 4 : 2;
  const size_t frame_bytes = (points * 4 + channels * spf) * word_bytes;
  const bool analog_unsigned = [&] {
    const C3dParameter* fmt = params.Find("ANALOG", "FORMAT");
    return fmt && !fmt->AsStrings().empty() && IEquals(fmt->AsStrings()[0], "UNSIGNED");
  }();
  const int64_t chunk_frames =
      frame_bytes ? std::max<int64_t>(1, (8 << 20) / static_cast<int64_t>(frame_bytes)) : 0;
  std::vector<uint8_t> buffer(static_cast<size_t>(std::min(chunk_frames, frames)) * frame_bytes);
  auto put = [&](uint8_t*& dst, float v) {
    if (options.float_data) {
      StoreFloat(dst, v, proc);
    } else {
      StoreI16(dst, static_cast<int16_t>(std::clamp(std::lround(v), -32768L, 32767L)), proc);
    }
    dst += word_bytes;
  };
  const float inv_scale = static_cast<float>(1.0 / scale);
  for (int64_t f0 = 0; f0 < frames && frame_bytes > 0; f0 += chunk_frames) {
    const int64_t n = std::min(chunk_frames, frames - f0);
    uint8_t* dst = buffer.data();
    for (int64_t f = f0; f < f0 + n; ++f) {
      for (size_t m = 0; m < points; ++m) {
        const size_t s = static_cast<size_t>(f) * points + m;
        const uint8_t fl = pts.flags[s];
        const float* p = &pts.positions_mm[3 * s];
        if (!SampleHasPosition(fl)) {
          for (int k = 0; k < 3; ++k) put(dst, 0.0f);
          put(dst, -1.0f);
          continue;
        }
        const bool computed = (fl & (kSampleFilled | kSampleInterpolated)) != 0;
        int res = computed ? 0 : static_cast<int>(std::lround(pts.residuals_mm[s] / residual_unit));
        // A measured point keeps a residual of at least one unit: zero means "computed" in C3D.
        if (!computed) res = std::clamp(res, 1, 255);
        const int mask = computed && write_flags ? fl : pts.camera_masks[s];
        const float w = static_cast<float>(((mask & 0x7f) << 8) | res);
        for (int k = 0; k < 3; ++k) put(dst, options.float_data ? p[k] : p[k] * inv_scale);
        put(dst, w);
      }
      for (size_t a = 0; a < channels * spf; ++a) {
        float v = file.analog_raw[static_cast<size_t>(f) * channels * spf + a];
        if (!options.float_data && analog_unsigned && v > 32767.0f) v -= 65536.0f;
        put(dst, v);
      }
    }
    out.Write(buffer.data(), static_cast<size_t>(n) * frame_bytes);
  }
  const size_t data_bytes = static_cast<size_t>(frames) * frame_bytes;
  const size_t pad = (kBlock - data_bytes % kBlock) % kBlock;  // as most readers expect
  const std::vector<uint8_t> zeros(pad, 0);
  out.Write(zeros.data(), zeros.size());
}

}  // namespace

void WriteC3d(const std::filesystem::path& path, const C3dFile& file,
              const C3dWriteOptions& options) {
  CheckWritable(path, file);
  const PointScale scale = ChoosePointScale(file.points, file.point_scale, options.float_data);
  const float signed_scale = static_cast<float>(options.float_data ? -scale.scale : scale.scale);
  C3dParameters params = WriterParameters(file, signed_scale, scale.any_flags);
  std::vector<uint8_t> param_bytes;
  const size_t data_start = EncodeParameterSection(params, options.processor, path, param_bytes);
  uint8_t header[kBlock] = {};
  EncodeHeader(WriterHeader(file, signed_scale, data_start), options.processor, header);
  AtomicFile out(path);
  out.Write(header, kBlock);
  out.Write(param_bytes.data(), param_bytes.size());
  WriteDataSection(out, file, params, scale.scale, options);
  out.Commit();
}

}  // namespace facemo
