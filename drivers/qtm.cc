#include "drivers/qtm.h"

#include <algorithm>

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "core/numbers.h"

namespace facemo::drivers {
namespace {

constexpr uint32_t kMaxPacket = 16u << 20;

template <typename T>
void Put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

class Cursor {
 public:
  Cursor(const std::string& s, size_t at, size_t end, const std::string& where)
      : s_(s), at_(at), end_(end), where_(where) {}
  template <typename T>
  T Get() {
    if (end_ - at_ < sizeof(T)) throw Error(where_ + ": a component ends inside a field");
    T v;
    std::memcpy(&v, s_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  uint32_t Count(size_t item_bytes) {
    const auto n = Get<uint32_t>();
    if (item_bytes && n > (end_ - at_) / item_bytes)
      throw Error(where_ + ": a count of " + std::to_string(n) + " does not fit the component");
    return n;
  }
  size_t at() const { return at_; }

 private:
  const std::string& s_;
  size_t at_, end_;
  std::string where_;
};

// The text between <tag> and </tag> after `from`, or "".
std::string Element(const std::string& xml, const std::string& tag, size_t from = 0,
                    size_t* end = nullptr) {
  const size_t a = xml.find("<" + tag + ">", from);
  if (a == std::string::npos) return "";
  const size_t b = xml.find("</" + tag + ">", a);
  if (b == std::string::npos) return "";
  if (end) *end = b + tag.size() + 3;
  return xml.substr(a + tag.size() + 2, b - a - tag.size() - 2);
}

}  // namespace

std::string EncodeQtmPacket(uint32_t type, const std::string& body) {
  std::string out;
  Put<uint32_t>(out, static_cast<uint32_t>(body.size() + 8));
  Put<uint32_t>(out, type);
  return out + body;
}

std::string QtmString(const std::string& text) { return text + std::string(1, '\0'); }

void QtmReader::Feed(const void* data, size_t bytes) {
  if (read_ > (1u << 20)) {
    buffer_.erase(0, read_);
    read_ = 0;
  }
  buffer_.append(static_cast<const char*>(data), bytes);
}

std::optional<QtmPacket> QtmReader::Next() {
  if (buffer_.size() - read_ < 8) return std::nullopt;
  uint32_t size, type;
  std::memcpy(&size, buffer_.data() + read_, 4);
  std::memcpy(&type, buffer_.data() + read_ + 4, 4);
  if (size < 8 || size > kMaxPacket)
    throw Error(source_ + ": QTM packet at byte " + std::to_string(offset_) + " declares " +
                std::to_string(size) + " bytes (expected 8 .. 16 MiB)");
  if (buffer_.size() - read_ < size) return std::nullopt;
  QtmPacket p;
  p.type = type;
  p.body = buffer_.substr(read_ + 8, size - 8);
  read_ += size;
  offset_ += size;
  return p;
}

std::string EncodeQtmData(const QtmFrame& f) {
  std::string body;
  Put<int64_t>(body, f.timestamp_us);
  Put<uint32_t>(body, f.frame_number);
  const uint32_t count = static_cast<uint32_t>(f.point_components.size()) + (f.timecode ? 1 : 0) +
                         (f.has_analog ? 1 : 0);
  Put<uint32_t>(body, count);
  auto component = [&](uint32_t type, const std::string& data) {
    Put<uint32_t>(body, static_cast<uint32_t>(data.size() + 8));
    Put<uint32_t>(body, type);
    body += data;
  };
  for (const uint32_t type : f.point_components) {
    const bool labelled = type == kQtm3d || type == kQtm3dRes;
    const bool residual = type == kQtm3dRes || type == kQtm3dNoLabelsRes;
    const std::vector<float>& points = labelled ? f.labelled : f.unlabelled;
    std::string c;
    Put<uint32_t>(c, static_cast<uint32_t>(points.size() / 4));
    Put<uint16_t>(c, 0);  // 2D drop rate
    Put<uint16_t>(c, 0);  // out-of-sync rate
    for (size_t i = 0; i + 3 < points.size(); i += 4) {
      Put<float>(c, points[i]), Put<float>(c, points[i + 1]), Put<float>(c, points[i + 2]);
      if (!labelled) Put<uint32_t>(c, static_cast<uint32_t>(i / 4 + 1));  // id
      if (residual) Put<float>(c, points[i + 3]);
    }
    component(type, c);
  }
  if (f.timecode) {
    std::string c;
    Put<uint32_t>(c, 1);
    Put<uint32_t>(c, 0);  // SMPTE
    Put<uint32_t>(c, 0);  // high word (unused for SMPTE)
    const auto& t = *f.timecode;
    Put<uint32_t>(c, static_cast<uint32_t>(t.hours & 0x1f) |
                         (static_cast<uint32_t>(t.minutes & 0x3f) << 5) |
                         (static_cast<uint32_t>(t.seconds & 0x3f) << 11) |
                         (static_cast<uint32_t>(t.frames & 0x1f) << 17) |
                         (static_cast<uint32_t>(t.subframe & 0x1ff) << 22));
    component(kQtmTimecode, c);
  }
  if (f.has_analog) {
    std::string c;
    Put<uint32_t>(c, 1);  // devices
    Put<uint32_t>(c, 1);  // id
    Put<uint32_t>(c, 1);  // channels
    Put<uint32_t>(c, static_cast<uint32_t>(f.analog.size()));
    if (!f.analog.empty()) {
      Put<uint32_t>(c, f.analog_first_sample);
      c.append(reinterpret_cast<const char*>(f.analog.data()), f.analog.size() * 4);
    }
    component(kQtmAnalog, c);
  }
  return EncodeQtmPacket(kQtmData, body);
}

QtmFrame DecodeQtmData(const std::string& body, const std::string& where) {
  QtmFrame f;
  Cursor h(body, 0, body.size(), where);
  f.timestamp_us = h.Get<int64_t>();
  f.frame_number = h.Get<uint32_t>();
  const uint32_t count = h.Count(8);
  size_t at = h.at();
  for (uint32_t k = 0; k < count; ++k) {
    Cursor c(body, at, body.size(), where);
    const auto size = c.Get<uint32_t>();
    const auto type = c.Get<uint32_t>();
    if (size < 8 || size > body.size() - at)
      throw Error(where + ": component " + std::to_string(k) + " declares " + std::to_string(size) +
                  " bytes, " + std::to_string(body.size() - at) + " left");
    Cursor d(body, at + 8, at + size, where + ", component type " + std::to_string(type));
    if (type == kQtm3dRes || type == kQtm3d) {
      const size_t per = type == kQtm3dRes ? 16 : 12;
      const uint32_t n = d.Count(0);
      d.Get<uint16_t>(), d.Get<uint16_t>();
      if (n > (size - 16) / per)
        throw Error(where + ": 3D marker count does not fit the component");
      f.labelled.reserve(n * 4);
      for (uint32_t i = 0; i < n; ++i) {
        const float x = d.Get<float>(), y = d.Get<float>(), z = d.Get<float>();
        const float r = type == kQtm3dRes ? d.Get<float>() : 0.0f;
        f.labelled.insert(f.labelled.end(), {x, y, z, r});
      }
    } else if (type == kQtm3dNoLabelsRes || type == kQtm3dNoLabels) {
      const size_t per = type == kQtm3dNoLabelsRes ? 20 : 16;
      const uint32_t n = d.Count(0);
      d.Get<uint16_t>(), d.Get<uint16_t>();
      if (n > (size - 16) / per)
        throw Error(where + ": unlabelled count does not fit the component");
      for (uint32_t i = 0; i < n; ++i) {
        const float x = d.Get<float>(), y = d.Get<float>(), z = d.Get<float>();
        d.Get<uint32_t>();
        const float r = type == kQtm3dNoLabelsRes ? d.Get<float>() : 0.0f;
        f.unlabelled.insert(f.unlabelled.end(), {x, y, z, r});
      }
    } else if (type == kQtmTimecode) {
      const uint32_t n = d.Count(12);
      for (uint32_t i = 0; i < n; ++i) {
        const auto kind = d.Get<uint32_t>();
        d.Get<uint32_t>();
        const auto low = d.Get<uint32_t>();
        if (kind == 0 && !f.timecode) {
          QtmTimecode t;
          t.hours = static_cast<int>(low & 0x1f);
          t.minutes = static_cast<int>((low >> 5) & 0x3f);
          t.seconds = static_cast<int>((low >> 11) & 0x3f);
          t.frames = static_cast<int>((low >> 17) & 0x1f);
          t.subframe = static_cast<int>((low >> 22) & 0x1ff);
          f.timecode = t;
        }
      }
    } else if (type == kQtmAnalog) {
      const uint32_t devices = d.Count(12);
      for (uint32_t i = 0; i < devices; ++i) {
        d.Get<uint32_t>();
        const uint32_t channels = d.Get<uint32_t>();
        const uint32_t samples = d.Get<uint32_t>();
        if (samples == 0) continue;
        const uint32_t first = d.Get<uint32_t>();
        if (channels != 0 && samples > (size / 4) / channels)
          throw Error(where + ": analog samples do not fit the component");
        for (uint32_t ch = 0; ch < channels; ++ch) {
          for (uint32_t s = 0; s < samples; ++s) {
            const float v = d.Get<float>();
            if (i == 0 && ch == 0) f.analog.push_back(v);
          }
        }
        if (i == 0) f.has_analog = true, f.analog_first_sample = first;
      }
    }
    at += size;  // unknown components are skipped by their size
  }
  return f;
}

std::string QtmParametersXml(double frequency_hz, const std::vector<std::string>& labels,
                             int analog_rate_hz, const std::vector<std::string>& sections,
                             const std::string& calibration_time) {
  auto wanted = [&](const char* name) {
    if (sections.empty()) return true;
    for (const auto& s : sections) {
      std::string l = s;
      std::transform(l.begin(), l.end(), l.begin(),
                     [](unsigned char c) { return std::tolower(c); });
      if (l == "all" || l == name) return true;
    }
    return false;
  };
  std::string x = "<QTM_Parameters_Ver_1.25>\n";
  if (wanted("general")) {
    // Every element Qualisys' SDK requires of a General section (ReadGeneralSettings fails
    // without one), with the values of a system that records on its own clock.
    const std::string actions_common =
        "<PreProcessing2D>True</PreProcessing2D>\n<Tracking>3D</Tracking>\n";
    const std::string stored =
        "<TwinSystemMerge>False</TwinSystemMerge>\n<SplineFill>False</SplineFill>\n";
    const std::string processing =
        "<AIM>False</AIM>\n<Track6DOF>False</Track6DOF>\n<ForceData>False</ForceData>\n"
        "<GazeVector>False</GazeVector>\n";
    const std::string exports =
        "<ExportTSV>False</ExportTSV>\n<ExportC3D>False</ExportC3D>\n"
        "<ExportMatlabFile>False</ExportMatlabFile>\n<ExportAviFile>False</ExportAviFile>\n";
    x += "<General>\n<Frequency>" + std::to_string(static_cast<int>(std::lround(frequency_hz))) +
         "</Frequency>\n<Capture_Time>0</Capture_Time>\n"
         "<Start_On_External_Trigger>False</Start_On_External_Trigger>\n"
         "<Start_On_Trigger_NO>False</Start_On_Trigger_NO>\n"
         "<Start_On_Trigger_NC>False</Start_On_Trigger_NC>\n"
         "<Start_On_Trigger_Software>False</Start_On_Trigger_Software>\n"
         "<External_Time_Base>\n<Enabled>False</Enabled>\n<Signal_Source>Control "
         "port</Signal_Source>\n"
         "<Signal_Mode>Periodic</Signal_Mode>\n<Frequency_Multiplier>1</Frequency_Multiplier>\n"
         "<Frequency_Divisor>1</Frequency_Divisor>\n<Frequency_Tolerance>1000</"
         "Frequency_Tolerance>\n"
         "<Nominal_Frequency>None</Nominal_Frequency>\n<Signal_Edge>Negative</Signal_Edge>\n"
         "<Signal_Shutter_Delay>0</Signal_Shutter_Delay>\n"
         "<Non_Periodic_Timeout>1</Non_Periodic_Timeout>\n</External_Time_Base>\n"
         "<External_Timestamp>\n<Enabled>False</Enabled>\n<Type>SMPTE</Type>\n"
         "<Frequency>30</Frequency>\n</External_Timestamp>\n"
         "<Processing_Actions>\n" +
         actions_common + stored + processing + exports +
         "</Processing_Actions>\n<RealTime_Processing_Actions>\n" + actions_common + processing +
         "</RealTime_Processing_Actions>\n<Reprocessing_Actions>\n" + actions_common + stored +
         processing + exports + "</Reprocessing_Actions>\n</General>\n";
  }
  if (wanted("3d")) {
    x += "<The_3D>\n<AxisUpwards>+Z</AxisUpwards>\n<CalibrationTime>" +
         (calibration_time.empty() ? std::string("1970-01-01 00:00:00") : calibration_time) +
         "</CalibrationTime>\n<Labels>" + std::to_string(labels.size()) + "</Labels>\n";
    for (const auto& l : labels)
      x += "<Label>\n<Name>" + l + "</Name>\n<RGBColor>65280</RGBColor>\n</Label>\n";
    x += "<Bones>\n</Bones>\n</The_3D>\n";
  }
  if (wanted("analog") && analog_rate_hz > 0) {
    x += "<Analog>\n<Device>\n<Device_ID>1</Device_ID>\n<Device_Name>scratch audio</Device_Name>\n"
         "<Channels>1</Channels>\n<Frequency>" +
         std::to_string(analog_rate_hz) +
         "</Frequency>\n<Unit>V</Unit>\n<Range>\n<Min>-1</Min>\n<Max>1</Max>\n</Range>\n"
         "<Channel>\n<Label>audio</Label>\n<Unit>V</Unit>\n</Channel>\n</Device>\n</Analog>\n";
  }
  return x + "</QTM_Parameters_Ver_1.25>\n";
}

QtmParameters ParseQtmParameters(const std::string& xml, const std::string& where) {
  QtmParameters p;
  const std::string general = Element(xml, "General");
  if (!ParseNumber(Element(general, "Frequency"), p.frequency_hz) ||
      !(p.frequency_hz > 0 && p.frequency_hz <= 100000))
    throw Error(where + ": General/Frequency: expected a capture rate, found '" +
                Element(general, "Frequency") + "'");
  const std::string the3d = Element(xml, "The_3D");
  size_t at = 0, end = 0;
  for (std::string label; !(label = Element(the3d, "Label", at, &end)).empty(); at = end)
    p.labels.push_back(Element(label, "Name"));
  if (p.labels.empty()) throw Error(where + ": The_3D: no labelled markers");
  const std::string analog = Element(xml, "Analog");
  if (!analog.empty()) {
    const std::string text = Element(Element(analog, "Device"), "Frequency");
    double rate = 0;
    if (!ParseNumber(text, rate) || !(rate > 0 && rate <= 1e6) || rate != std::floor(rate))
      throw Error(where + ": Analog/Device/Frequency: expected a whole sample rate in Hz, found '" +
                  text + "'");
    p.analog_rate_hz = static_cast<int>(rate);
  }
  return p;
}

namespace {

class QtmSource : public MarkerSource {
 public:
  QtmSource(std::string host, int port) : host_(std::move(host)), port_(port) {
    fd_ = TcpConnect(host_, port_);
    if (fd_ < 0) throw Error(name() + ": connection refused");
  }
  ~QtmSource() override {
    if (fd_ >= 0) close(fd_);
  }
  std::string name() const override { return "qtm://" + host_ + ":" + std::to_string(port_); }

  std::optional<DecodedMessage> Next(const std::atomic<bool>& stop) override {
    if (!pending_.empty()) return Pop();
    if (ended_) return std::nullopt;
    if (!started_) {
      Start(stop);
      return Pop();  // HELLO, then DESCRIBE
    }
    for (;;) {
      const auto p = Read(stop);
      if (!p) return std::nullopt;
      if (p->type == kQtmData) {
        const QtmFrame q = DecodeQtmData(p->body, name() + ": data packet");
        if (q.labelled.size() != 4 * labels_.size())
          throw Error(name() + ": a frame with " + std::to_string(q.labelled.size() / 4) +
                      " labelled markers, the parameters named " + std::to_string(labels_.size()));
        Frame f;
        f.frame_number = q.frame_number;
        f.capture_time_s = q.timestamp_us / 1e6;
        f.send_time_s = f.capture_time_s;  // QTM sends no send time: latency includes processing
        f.receive_time_s = WallSeconds();
        f.labelled = q.labelled;
        for (size_t i = 0; i < f.labelled.size(); i += 4) {
          if (std::isnan(f.labelled[i]))
            f.labelled[i] = f.labelled[i + 1] = f.labelled[i + 2] = 0, f.labelled[i + 3] = -1;
        }
        for (size_t i = 0; i + 3 < q.unlabelled.size(); i += 4)
          f.unlabelled.insert(f.unlabelled.end(),
                              {q.unlabelled[i], q.unlabelled[i + 1], q.unlabelled[i + 2]});
        if (q.timecode) {
          const auto& t = *q.timecode;
          f.timecode_frame = ((t.hours * 60 + t.minutes) * 60 + t.seconds) * 30 + t.frames;
          f.subframe = static_cast<uint8_t>(t.subframe);
        }
        Push(std::move(f));
        if (q.has_analog && !q.analog.empty() && analog_rate_ > 0) {
          AudioChunk a;
          a.sample_rate_hz = static_cast<uint32_t>(analog_rate_);
          a.channels = 1;
          a.first_sample = q.analog_first_sample;
          for (float v : q.analog)
            a.samples.push_back(static_cast<int16_t>(
                std::lround(std::clamp(v, -1.0f, 32767.0f / 32768.0f) * 32768.0f)));
          Push(std::move(a));
        }
        return Pop();
      }
      if (p->type == kQtmEvent && !p->body.empty()) {
        const auto e = static_cast<uint8_t>(p->body[0]);
        if (e == kQtmEventCaptureStarted || e == kQtmEventRtFromFileStarted) {
          Push(StreamEvent{0, last_frame_ + 1, "take start (QTM event " + std::to_string(e) + ")"});
          return Pop();
        }
        if (e == kQtmEventCaptureStopped || e == kQtmEventRtFromFileStopped) {
          Push(StreamEvent{1, last_frame_, "take stop (QTM event " + std::to_string(e) + ")"});
          Push(End{last_frame_});
          ended_ = true;
          return Pop();
        }
        continue;
      }
      if (p->type == kQtmNoMoreData) {
        Push(End{last_frame_});
        ended_ = true;
        return Pop();
      }
      if (p->type == kQtmError)
        throw Error(name() + ": QTM error: " + p->body.substr(0, p->body.find('\0')));
      // Command replies and other packets while streaming: nothing to record.
    }
  }

 private:
  void Send(const std::string& command) {
    if (!SendAll(fd_, EncodeQtmPacket(kQtmCommand, QtmString(command))))
      throw Error(name() + ": the server went away while sending '" + command + "'");
  }
  std::optional<QtmPacket> Read(const std::atomic<bool>& stop) {
    for (;;) {
      if (auto p = reader_.Next()) return p;
      if (stop) return std::nullopt;
      pollfd pf{fd_, POLLIN, 0};
      if (poll(&pf, 1, 100) <= 0) continue;
      char buf[1 << 16];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        notes.push_back("the QTM server closed the connection before the end of the take");
        ended_ = true;
        return std::nullopt;
      }
      reader_.Feed(buf, static_cast<size_t>(n));
    }
  }
  std::string Expect(uint32_t type, const std::atomic<bool>& stop, const std::string& step) {
    for (;;) {
      const auto p = Read(stop);
      if (!p) throw Error(name() + ": no answer to " + step);
      if (p->type == kQtmError)
        throw Error(name() + ": " + step + ": QTM error: " + p->body.substr(0, p->body.find('\0')));
      if (p->type == type) return p->body.substr(0, p->body.find('\0'));
    }
  }
  void Start(const std::atomic<bool>& stop) {
    started_ = true;
    const std::string hello = Expect(kQtmCommand, stop, "the connection");
    if (hello.find("QTM RT Interface connected") == std::string::npos)
      throw Error(name() + ": expected 'QTM RT Interface connected', found '" + hello + "'");
    Send("Version 1.25");
    const std::string v = Expect(kQtmCommand, stop, "Version 1.25");
    if (v.find("Version set to") == std::string::npos)
      throw Error(name() + ": the server refused protocol version 1.25: '" + v + "'");
    Send("GetParameters General 3D Analog");
    const auto params = ParseQtmParameters(Expect(kQtmXml, stop, "GetParameters"), name());
    labels_ = params.labels;
    analog_rate_ = params.analog_rate_hz;
    Hello h;
    h.frame_rate_hz = params.frequency_hz;
    h.timecode_standard = Mks1TimecodeCode(
        TimecodeStandard::k30);  // QTM's SMPTE entries carry no rate: 30 fps numbering assumed
    h.subframes_per_frame =
        static_cast<uint8_t>(std::max(1.0, std::round(params.frequency_hz / 30)));
    h.rig = "Qualisys QTM RT protocol 1.25 at " + host_ + ":" + std::to_string(port_);
    Describe d;
    d.labels = labels_;
    Push(h);
    Push(d);
    Send("StreamFrames AllFrames 3DRes 3DNoLabelsRes Timecode" +
         std::string(analog_rate_ > 0 ? " Analog" : ""));
  }
  void Push(Message m) {
    if (const auto* f = std::get_if<Frame>(&m)) last_frame_ = f->frame_number;
    pending_.push_back({std::move(m), sequence_++, 0, 0});
  }
  std::optional<DecodedMessage> Pop() {
    DecodedMessage d = std::move(pending_.front());
    pending_.erase(pending_.begin());
    return d;
  }

  std::string host_;
  int port_;
  int fd_ = -1;
  QtmReader reader_{"qtm"};
  bool started_ = false, ended_ = false;
  std::vector<std::string> labels_;
  int analog_rate_ = 0;
  int64_t last_frame_ = 0;
  uint64_t sequence_ = 0;
  std::vector<DecodedMessage> pending_;
};

}  // namespace

std::unique_ptr<MarkerSource> OpenQtmSource(const std::string& host, int port) {
  return std::make_unique<QtmSource>(host, port);
}

}  // namespace facemo::drivers
