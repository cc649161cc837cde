// Bytes already in memory read as a std::istream, without a copy: the in-memory entry points of
// the text readers (ReadTrcBytes, ReadTextGridBytes, ...) use it, so a fuzz target or a network
// buffer parses exactly as a file would.
#pragma once

#include <cstdint>
#include <istream>
#include <span>
#include <streambuf>

namespace facemo {

class MemoryInput : public std::istream {
 public:
  explicit MemoryInput(std::span<const uint8_t> bytes) : std::istream(nullptr), buffer_(bytes) {
    rdbuf(&buffer_);
  }

 private:
  class Buffer : public std::streambuf {
   public:
    explicit Buffer(std::span<const uint8_t> bytes) {
      char* begin = const_cast<char*>(reinterpret_cast<const char*>(bytes.data()));
      setg(begin, begin, begin + bytes.size());
    }
  };
  Buffer buffer_;
};

}  // namespace facemo
