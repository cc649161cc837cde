// fuzz_seeds DIR [FILES_DIR]: writes the streams target's seeds with facemo's own encoders, one
// file per protocol (an mks1 stream, a QTM RT exchange, a QTM data body, the QTM parameters XML, a
// Vicon capture broadcast, USB-MIDI time code, boot-keyboard reports), so the fuzzer starts from
// well-formed messages of every kind the target decodes; with FILES_DIR also small C3D files in
// every processor encoding (integer and float), a small TRC and small WAVs (16-bit, 24-bit, float,
// a BWF), a small trajectory and window model (learn/trajectory.h, learn/window.h), a small ROM
// calibration and facemo's ROM sheet (learn/rom.h): inputs of a
// few kilobytes that reach the data decoding at thousands of executions a second, where the real
// files (up to 2 MB) are read whole on every execution.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "core/c3d.h"
#include "core/trc.h"
#include "core/wav.h"
#include "drivers/mks1.h"
#include "drivers/qtm.h"
#include "drivers/vicon_broadcast.h"
#include "learn/rom.h"
#include "learn/trajectory.h"
#include "learn/window.h"

namespace {

void Write(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Small files of the formats the reader targets take, written by facemo's own writers.
void WriteFileSeeds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  facemo::MarkerTrajectories m;
  m.labels = {"UL", "LL", "LCL", "JAW"};
  m.rate_hz = 120;
  m.Resize(12);
  for (int64_t f = 0; f < 12; ++f) {
    for (int k = 0; k < 4; ++k) {
      if (f == 5 && k == 2) continue;  // one occluded sample
      m.set_position(f, k, Eigen::Vector3f(10.0f * k, 0.5f * f, -3.25f + k));
    }
  }
  facemo::C3dFile c3d;
  c3d.points = m;
  c3d.events.push_back({facemo::EventKind::kMark, 0.05, "take start", "General", "", ""});
  const std::pair<facemo::C3dProcessor, const char*> processors[] = {
      {facemo::C3dProcessor::kIntel, "intel"},
      {facemo::C3dProcessor::kDec, "dec"},
      {facemo::C3dProcessor::kMips, "mips"}};
  for (const auto& [processor, name] : processors) {
    for (bool float_data : {true, false}) {
      facemo::WriteC3d(
          dir / (std::string("small-") + name + (float_data ? "-float" : "-int") + ".c3d"), c3d,
          {processor, float_data});
    }
  }
  facemo::WriteTrc(dir / "small.trc", m);
  // A trajectory model of two phones and three coordinates.
  facemo::learn::LipTake lips;
  lips.name = "seed";
  lips.rate_hz = 100;
  for (int i = 0; i < 8; ++i) lips.phones.push_back({0.1 * i, 0.1 * (i + 1), i % 2 ? "P" : "AA"});
  lips.frames.resize(3, 80);
  lips.valid.assign(80, true);
  for (int f = 0; f < 80; ++f) lips.frames.col(f) << ((f / 10) % 2 ? 0.0 : 5.0), 0.1 * f, 1.0;
  std::ofstream(dir / "trajectory.json")
      << facemo::learn::LearnTrajectoryModel({lips}, {}).ToJson().dump() << "\n";
  facemo::learn::WindowOptions small_window;
  small_window.half_width = 1;  // a seed of a few kB
  std::ofstream(dir / "window.json")
      << facemo::learn::LearnWindowModel({lips}, small_window).ToJson().dump() << "\n";
  // A calibration of four markers and two shapes, and facemo's ROM sheet (learn/rom.h).
  facemo::learn::Calibration cal;
  cal.subject = "seed";
  cal.markers = {"UL", "LL", "LCL", "LCR"};
  cal.rest_mm = Eigen::VectorXd::LinSpaced(12, -30, 30);
  cal.shapes = {"jawOpen", "mouthSmileLeft"};
  cal.columns_mm = Eigen::MatrixXd::Constant(12, 2, 1.5);
  cal.poses = {{"jaw_open", 1, 60, 3.9, 0.01, 0.4}};
  std::ofstream(dir / "calibration.json") << cal.ToJson().dump() << "\n";
  std::ofstream(dir / "rom-poses.json")
      << facemo::learn::RomPosesToJson(facemo::learn::DefaultRomPoses()).dump() << "\n";
  facemo::Audio audio;
  audio.sample_rate_hz = 8000;
  for (int i = 0; i < 400; ++i) audio.samples.push_back(0.5f * std::sin(0.05f * i));
  for (auto [encoding, name] : {std::pair{facemo::SampleEncoding::kPcm16, "pcm16"},
                                {facemo::SampleEncoding::kPcm24, "pcm24"},
                                {facemo::SampleEncoding::kFloat32, "float"}}) {
    audio.encoding = encoding;
    facemo::WriteWav(dir / (std::string("small-") + name + ".wav"), audio);
  }
  audio.encoding = facemo::SampleEncoding::kPcm16;
  audio.bext = facemo::BroadcastInfo{};
  audio.bext->time_reference = 8000ull * 36000;
  facemo::WriteWav(dir / "small-bwf.wav", audio);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace facemo::drivers;
  if (argc != 2 && argc != 3) {
    std::cerr << "usage: fuzz_seeds DIR [FILES_DIR]\n";
    return 2;
  }
  if (argc == 3) WriteFileSeeds(argv[2]);
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  const std::vector<std::string> labels = {"nose", "lip_upper", "lip_lower"};

  // mks1: every message type once, frames with an occluded and an unlabelled marker.
  std::string mks = Mks1StreamHeader();
  uint64_t seq = 0;
  mks += EncodeMks1(Hello{120.0, 5, 1, "fuzz_seeds"}, seq++);
  mks += EncodeMks1(Describe{"performer", "t", "a sentence", "happy", labels}, seq++);
  for (int f = 0; f < 3; ++f) {
    Frame fr;
    fr.frame_number = f;
    fr.capture_time_s = f / 120.0;
    fr.send_time_s = fr.capture_time_s + 0.001;
    fr.timecode_frame = 3600 * 30 + f;
    fr.labelled = {0, 0, 0, 0.1f, 1, 2, 3, 0.2f, 4, 5, 6, -1};
    fr.unlabelled = {7, 8, 9};
    mks += EncodeMks1(fr, seq++);
  }
  mks += EncodeMks1(AudioChunk{48000, 1, 0, {0, 100, -100, 32767, -32768}}, seq++);
  mks += EncodeMks1(StreamEvent{2, 1, "mark"}, seq++);
  mks += EncodeMks1(End{2}, seq++);
  Write(dir / "stream.mks", mks);

  // QTM RT: the server's side of a session (greeting, XML, data, event, no more data).
  QtmFrame q;
  q.timestamp_us = 123456;
  q.frame_number = 7;
  q.labelled = {0, 0, 0, 0.1f, 1, 2, 3, 0.2f, NAN, NAN, NAN, 0};
  q.unlabelled = {7, 8, 9, 0.3f};
  q.timecode = QtmTimecode{1, 2, 3, 4, 0};
  q.analog = {0.1f, -0.2f, 0.3f};
  q.has_analog = true;
  const std::string data = EncodeQtmData(q);
  const std::string xml = QtmParametersXml(120.0, labels, 48000);
  std::string qtm = EncodeQtmPacket(kQtmCommand, QtmString("QTM RT Interface connected"));
  qtm += EncodeQtmPacket(kQtmCommand, QtmString("Version set to 1.25"));
  qtm += EncodeQtmPacket(kQtmXml, QtmString(xml));
  qtm += EncodeQtmPacket(kQtmData, data);
  qtm += EncodeQtmPacket(kQtmEvent, std::string(1, static_cast<char>(kQtmEventRtFromFileStopped)));
  qtm += EncodeQtmPacket(kQtmNoMoreData, "");
  Write(dir / "qtm-session.bin", qtm);
  Write(dir / "qtm-data-body.bin", data);
  Write(dir / "qtm-parameters.xml", xml);

  CaptureBroadcast b;
  b.name = "take_001";
  b.notes = "notes";
  b.database_path = "D:/db";
  b.packet_id = 42;
  Write(dir / "vicon-start.xml", EncodeCaptureBroadcast(b));

  // USB-MIDI: a full-frame SysEx (CIN 4 start/continue, CIN 7 end with three bytes), then eight
  // quarter frames (CIN 2); boot-keyboard reports pressing and releasing key 0x05.
  std::string midi = {0x04, char(0xF0), 0x7F, 0x7F, 0x04, 0x01,       0x01, 0x21,
                      0x04, 0x02,       0x03, 0x04, 0x05, char(0xF7), 0x00, 0x00};
  for (int piece = 0; piece < 8; ++piece)
    midi += std::string{0x02, char(0xF1), static_cast<char>(piece << 4 | (piece & 1)), 0x00};
  Write(dir / "usb-midi-mtc.bin", midi);
  std::string pedal(16, '\0');
  pedal[2] = 0x05;
  Write(dir / "usb-hid-pedal.bin", pedal);
  return 0;
}
