// C3D read and write (https://www.c3d.org, "The C3D File Format User Guide").
//
// The classes mirror the specification: a 512-byte header block, a parameter section of groups
// and parameters, then the 3D point and analog data, frame by frame. All three processor types
// are read and written: Intel (little-endian IEEE), DEC (little-endian integers, VAX F floats) and
// SGI/MIPS (big-endian IEEE); integer (scaled) and floating-point data. Parameters are kept
// intact on a round trip; only the ones that describe the data layout are regenerated on write.
// Layout and quirks: docs/formats/c3d.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/markers.h"

namespace facemo {

enum class C3dProcessor : uint8_t { kIntel = 84, kDec = 85, kMips = 86 };
const char* C3dProcessorName(C3dProcessor p);  // "Intel", "DEC", "SGI/MIPS"

// Parameter element type as stored: -1 char, 1 byte, 2 int16, 4 float.
enum class C3dType : int8_t { kChar = -1, kByte = 1, kInt16 = 2, kFloat = 4 };

// One parameter; values are held in host representation (floats as IEEE), whatever the file's
// processor type was.
struct C3dParameter {
  std::string name;
  std::string description;
  bool locked = false;
  C3dType type = C3dType::kInt16;
  std::vector<int> dims;       // dims[0] varies fastest; empty = scalar
  std::vector<uint8_t> bytes;  // element_count() * element_size(), host byte order

  size_t element_size() const {
    return static_cast<size_t>(type == C3dType::kChar ? 1 : static_cast<int>(type));
  }
  size_t element_count() const;

  // Values as numbers: int16 and byte parameters widen, floats convert. Char: empty.
  std::vector<double> AsNumbers() const;
  // Int16 values read as unsigned 16-bit (counts above 32767, e.g. POINT:FRAMES, POINT:USED).
  std::vector<uint32_t> AsUnsigned() const;
  // Char arrays: one string per column of dims[0] characters, trailing blanks and NULs trimmed.
  std::vector<std::string> AsStrings() const;

  static C3dParameter Int16s(std::string name, const std::vector<int>& values,
                             std::vector<int> dims = {});
  static C3dParameter Floats(std::string name, const std::vector<float>& values,
                             std::vector<int> dims = {});
  // Strings padded with blanks to width (at least the longest string; at least 1).
  static C3dParameter Strings(std::string name, const std::vector<std::string>& values,
                              int width = 0);
  bool operator==(const C3dParameter&) const = default;
};

struct C3dGroup {
  int id = 0;  // 1..127 in the file
  std::string name;
  std::string description;
  bool locked = false;
  std::vector<C3dParameter> parameters;

  const C3dParameter* Find(const std::string& parameter) const;
  bool operator==(const C3dGroup&) const = default;
};

// Names compare case-insensitively, as the specification asks.
struct C3dParameters {
  std::vector<C3dGroup> groups;

  const C3dGroup* FindGroup(const std::string& group) const;
  const C3dParameter* Find(const std::string& group, const std::string& parameter) const;
  // Inserts or replaces group:parameter (keeps description and lock of a replaced one).
  void Set(const std::string& group, C3dParameter parameter);
  void Remove(const std::string& group, const std::string& parameter);
  bool operator==(const C3dParameters&) const = default;
};

struct C3dFile {
  C3dProcessor processor = C3dProcessor::kIntel;
  C3dParameters parameters;

  // 3D points, labels from POINT:LABELS (+ LABELS2.. past 255). Occluded samples are those whose
  // residual word was negative.
  MarkerTrajectories points;
  double point_scale = -0.1;      // POINT:SCALE: negative = float data; |scale| = residual unit
  int max_interpolation_gap = 0;  // header word 6

  // Analog samples exactly as stored (int16 values widened to float, or floats), sample-major:
  // analog_raw[s * analog_channel_count + c]. Use DecodeAnalog() for values in units.
  std::vector<float> analog_raw;
  int analog_channel_count = 0;
  int analog_samples_per_frame = 0;

  std::vector<Event> events;  // from the EVENT group, else from the header's event block

  // Quirks met while reading (vendor, what was wrong, what was done); empty for a clean file.
  std::vector<std::string> warnings;
};

struct C3dReadOptions {
  bool read_data = true;         // false: header and parameters only (facemo-info's fast path)
  bool allow_truncated = false;  // true: a file cut short keeps its complete frames (a warning)
};

struct C3dWriteOptions {
  C3dProcessor processor = C3dProcessor::kIntel;
  bool float_data = true;  // false: scaled int16, scale chosen to fit unless keep_scale
};

C3dFile ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options = {});
// The same from bytes in memory; `name` stands for the file in messages.
C3dFile ReadC3dBytes(std::span<const uint8_t> bytes, const std::string& name,
                     const C3dReadOptions& options = {});

// Writes atomically (temporary name, then rename). Regenerates POINT:USED/FRAMES/SCALE/RATE/
// DATA_START/LABELS, ANALOG:USED/RATE, TRIAL:ACTUAL_START_FIELD/END_FIELD, EVENT:*; keeps all else.
void WriteC3d(const std::filesystem::path& path, const C3dFile& file,
              const C3dWriteOptions& options = {});

// Analog values in units: (raw - ANALOG:OFFSET[c]) * ANALOG:SCALE[c] * ANALOG:GEN_SCALE.
AnalogChannels DecodeAnalog(const C3dFile& file);

}  // namespace facemo
