// drivers/mks1: the codec round-trips every message in any chunking, skips unknown types by
// their length, and names damage keeping what came before it.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/take.h"
#include "drivers/mks1.h"
#include "drivers/qtm.h"
#include "drivers/sources.h"
#include "drivers/vicon_broadcast.h"
#include "tests/support/testing.h"

namespace facemo::drivers {
namespace {

std::vector<Message> Sample() {
  Frame f;
  f.frame_number = 42;
  f.capture_time_s = 1.5;
  f.send_time_s = 1.5001;
  f.timecode_frame = 1080000;
  f.subframe = 3;
  f.labelled = {1, 2, 3, 0.1f, 4, 5, 6, -1};
  f.unlabelled = {7, 8, 9};
  AudioChunk a;
  a.sample_rate_hz = 48000;
  a.channels = 2;
  a.first_sample = 400;
  a.samples = {1, -2, 3, -32768};
  return {Hello{120.0, 5, 4, "rig"},
          Describe{"subject", "take", "a sentence", "happy", {"A", "B"}},
          f,
          a,
          StreamEvent{2, 42, "pedal"},
          End{42}};
}

TEST(Mks1, RoundTripsInAnyChunkingAndSkipsUnknownMessages) {
  const auto messages = Sample();
  std::string stream = Mks1StreamHeader();
  for (size_t i = 0; i < messages.size(); ++i) stream += EncodeMks1(messages[i], i);
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    Mks1Decoder d("test");
    std::vector<DecodedMessage> got;
    for (size_t at = 0; at < stream.size();) {
      const size_t n = std::min(stream.size() - at, static_cast<size_t>(1 + rng() % 40));
      d.Feed(stream.data() + at, n);
      at += n;
      while (auto m = d.Next()) got.push_back(*m);
    }
    ASSERT_EQ(got.size(), messages.size());
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].sequence, i);
      EXPECT_EQ(got[i].message.index(), messages[i].index());
    }
    const auto& f = std::get<Frame>(got[2].message);
    EXPECT_EQ(f.labelled, std::get<Frame>(messages[2]).labelled);
    EXPECT_EQ(f.unlabelled, std::get<Frame>(messages[2]).unlabelled);
    EXPECT_EQ(f.timecode_frame, 1080000);
    EXPECT_EQ(std::get<AudioChunk>(got[3].message).samples,
              std::get<AudioChunk>(messages[3]).samples);
    EXPECT_EQ(std::get<Describe>(got[1].message).labels, (std::vector<std::string>{"A", "B"}));
    EXPECT_EQ(d.pending(), 0u);
  }
  // A message of an unknown type (from a newer sender) is skipped by its length.
  std::string unknown = EncodeMks1(End{1}, 0);
  unknown[4] = 99;
  const uint32_t crc = Mks1Crc(unknown.data(), unknown.size() - 4);
  std::memcpy(unknown.data() + unknown.size() - 4, &crc, 4);
  const std::string s2 = Mks1StreamHeader() + unknown + EncodeMks1(End{7}, 1);
  Mks1Decoder d("x");
  d.Feed(s2.data(), s2.size());
  const auto m = d.Next();
  ASSERT_TRUE(m);
  EXPECT_EQ(std::get<End>(m->message).last_frame_number, 7);
  EXPECT_EQ(d.skipped(), 1);
}

TEST(Mks1, DamageIsNamedAndWhatCameBeforeIsKept) {
  const auto messages = Sample();
  std::string stream = Mks1StreamHeader();
  for (size_t i = 0; i < messages.size(); ++i) stream += EncodeMks1(messages[i], i);
  const size_t third = 8 + EncodeMks1(messages[0], 0).size() + EncodeMks1(messages[1], 1).size();
  std::string bad = stream;
  bad[third + 20] ^= 0x40;  // inside the FRAME
  Mks1Decoder d("stream.mks");
  d.Feed(bad.data(), bad.size());
  ASSERT_TRUE(d.Next());
  ASSERT_TRUE(d.Next());
  try {
    d.Next();
    ADD_FAILURE() << "a damaged message was accepted";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("stream.mks"), std::string::npos) << w;
    EXPECT_NE(w.find("byte " + std::to_string(third)), std::string::npos) << w;
    EXPECT_NE(w.find("CRC"), std::string::npos) << w;
  }
  // An impossible length is refused before anything is allocated.
  std::string huge = Mks1StreamHeader() + EncodeMks1(End{1}, 0);
  huge[8 + 3] = 0x7f;
  Mks1Decoder h("huge");
  h.Feed(huge.data(), huge.size());
  EXPECT_THROW(h.Next(), Error);
  // Not mks1 at all; a truncated tail stays pending.
  Mks1Decoder n("not");
  n.Feed("RIFF1234", 8);
  EXPECT_THROW(n.Next(), Error);
  Mks1Decoder t("tail");
  t.Feed(stream.data(), stream.size() - 3);
  int count = 0;
  while (t.Next()) ++count;
  EXPECT_EQ(count, static_cast<int>(messages.size()) - 1);
  EXPECT_GT(t.pending(), 0u);
}

}  // namespace
}  // namespace facemo::drivers
