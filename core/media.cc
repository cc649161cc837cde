#include "core/media.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libavutil/timecode.h>
#include <libswresample/swresample.h>
}

#include <algorithm>
#include <cctype>
#include <cmath>
#include <memory>

#include "core/error.h"
#include "core/log.h"
#include "core/numbers.h"
#include "core/wav.h"

namespace facemo {
namespace {

std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

// FFmpeg's AVERROR codes become facemo::Error here, once.
void Check(int rc, const std::filesystem::path& path, const char* what) {
  if (rc < 0) throw Error(path.string() + ": " + what + ": " + AvError(rc));
}

using FormatContext = std::unique_ptr<AVFormatContext, void (*)(AVFormatContext*)>;

// The container opened and its streams probed.
FormatContext OpenMedia(const std::filesystem::path& path) {
  av_log_set_level(AV_LOG_ERROR);  // FFmpeg's notices would mix with our stderr
  AVFormatContext* raw = nullptr;
  Check(avformat_open_input(&raw, path.c_str(), nullptr, nullptr), path, "cannot open");
  FormatContext fmt(raw, [](AVFormatContext* f) { avformat_close_input(&f); });
  Check(avformat_find_stream_info(fmt.get(), nullptr), path, "cannot read stream info");
  return fmt;
}

}  // namespace

DecodedAudio DecodeAudio(const std::filesystem::path& path, int rate_hz, bool keep_codec_delay) {
  const FormatContext fmt = OpenMedia(path);
  const AVCodec* codec = nullptr;
  const int stream_idx = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_AUDIO, -1, -1, &codec, 0);
  if (stream_idx < 0) throw Error(path.string() + ": audio stream: expected one, found none");
  AVStream* stream = fmt->streams[stream_idx];
  std::unique_ptr<AVCodecContext, void (*)(AVCodecContext*)> dec(
      avcodec_alloc_context3(codec), [](AVCodecContext* c) { avcodec_free_context(&c); });
  Check(avcodec_parameters_to_context(dec.get(), stream->codecpar), path, "codec parameters");
  if (keep_codec_delay) dec->flags2 |= AV_CODEC_FLAG2_SKIP_MANUAL;
  Check(avcodec_open2(dec.get(), codec, nullptr), path, "cannot open the audio decoder");

  DecodedAudio out;
  out.rate_hz = rate_hz;
  out.source_rate_hz = dec->sample_rate;
  out.source_channels = dec->ch_layout.nb_channels;
  out.codec = codec->name;
  if (stream->start_time != AV_NOPTS_VALUE)
    out.start_time_s = static_cast<double>(stream->start_time) * av_q2d(stream->time_base);

  SwrContext* swr_raw = nullptr;
  AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
  Check(swr_alloc_set_opts2(&swr_raw, &mono, AV_SAMPLE_FMT_FLT, rate_hz, &dec->ch_layout,
                            dec->sample_fmt, dec->sample_rate, 0, nullptr),
        path, "resampler");
  std::unique_ptr<SwrContext, void (*)(SwrContext*)> swr(swr_raw,
                                                         [](SwrContext* s) { swr_free(&s); });
  av_opt_set_int(swr.get(), "filter_size", 32, 0);
  Check(swr_init(swr.get()), path, "resampler");

  std::unique_ptr<AVPacket, void (*)(AVPacket*)> pkt(av_packet_alloc(),
                                                     [](AVPacket* p) { av_packet_free(&p); });
  std::unique_ptr<AVFrame, void (*)(AVFrame*)> frame(av_frame_alloc(),
                                                     [](AVFrame* f) { av_frame_free(&f); });
  std::vector<float> chunk;
  auto drain = [&](bool flush) {
    while (true) {
      const int rc = avcodec_receive_frame(dec.get(), frame.get());
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) break;
      Check(rc, path, "decoding audio");
      const int max_out = swr_get_out_samples(swr.get(), frame->nb_samples);
      chunk.resize(static_cast<size_t>(std::max(max_out, 0)));
      uint8_t* dst = reinterpret_cast<uint8_t*>(chunk.data());
      const int got =
          swr_convert(swr.get(), &dst, max_out, const_cast<const uint8_t**>(frame->extended_data),
                      frame->nb_samples);
      Check(got, path, "resampling");
      out.samples.insert(out.samples.end(), chunk.begin(), chunk.begin() + got);
      av_frame_unref(frame.get());
    }
    if (flush) {
      const int max_out = swr_get_out_samples(swr.get(), 0);
      chunk.resize(static_cast<size_t>(std::max(max_out, 0)));
      uint8_t* dst = reinterpret_cast<uint8_t*>(chunk.data());
      const int got = swr_convert(swr.get(), &dst, max_out, nullptr, 0);
      if (got > 0) out.samples.insert(out.samples.end(), chunk.begin(), chunk.begin() + got);
    }
  };
  while (av_read_frame(fmt.get(), pkt.get()) >= 0) {
    if (pkt->stream_index == stream_idx) {
      const int rc = avcodec_send_packet(dec.get(), pkt.get());
      if (rc < 0 && rc != AVERROR(EAGAIN)) Check(rc, path, "decoding audio");
      drain(false);
    }
    av_packet_unref(pkt.get());
  }
  avcodec_send_packet(dec.get(), nullptr);
  drain(true);
  if (out.samples.empty()) throw Error(path.string() + ": audio stream: decoded no samples");
  // Float files can hold NaN or infinite samples (a damaged recording): they become silence, said
  // once, so that no correlation or recogniser ever sees a non-number.
  size_t bad = 0, first = 0;
  for (size_t i = 0; i < out.samples.size(); ++i) {
    if (!std::isfinite(out.samples[i])) {
      if (bad++ == 0) first = i;
      out.samples[i] = 0.0f;
    }
  }
  if (bad > 0) {
    LogWarning(path.string() + ": " + std::to_string(bad) + " audio samples at " +
               std::to_string(rate_hz) +
               " Hz came out non-finite (NaN or infinite in the file) and are read as silence, "
               "the first at " +
               FormatFixed(static_cast<double>(first) / rate_hz, 3) + " s");
  }
  return out;
}

std::optional<MediaTimecode> ReadMediaTimecode(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".wav" || ext == ".bwf") {
    AudioInfo info;
    try {
      info = ReadAudioInfo(path);
    } catch (const Error&) {
      return std::nullopt;  // not a WAV libsndfile reads: FFmpeg may still, and says why not
    }
    if (!info.bext || info.bext->time_reference == 0 || info.sample_rate_hz <= 0)
      return std::nullopt;
    MediaTimecode tc;
    tc.source = "bext";
    tc.audio_start_s = static_cast<double>(info.bext->time_reference) / info.sample_rate_hz;
    return tc;
  }
  const FormatContext fmt = OpenMedia(path);
  const int video = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  const int audio = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0);
  if (audio < 0) return std::nullopt;  // DecodeAudio says what is missing
  // The tag: on the video stream (MOV/MP4 copy the tmcd track's label there), on a tmcd data
  // stream, or on the container (MXF, MKV).
  const AVDictionaryEntry* tag = nullptr;
  const AVStream* rate_stream = video >= 0 ? fmt->streams[video] : nullptr;
  if (video >= 0) tag = av_dict_get(fmt->streams[video]->metadata, "timecode", nullptr, 0);
  for (unsigned i = 0; !tag && i < fmt->nb_streams; ++i) {
    tag = av_dict_get(fmt->streams[i]->metadata, "timecode", nullptr, 0);
    if (tag && !rate_stream) rate_stream = fmt->streams[i];
  }
  if (!tag) tag = av_dict_get(fmt->metadata, "timecode", nullptr, 0);
  if (!tag) return std::nullopt;
  AVRational rate = {0, 1};
  if (rate_stream) {
    rate = rate_stream->avg_frame_rate.num > 0 ? rate_stream->avg_frame_rate
                                               : rate_stream->r_frame_rate;
  }
  // A tag that is not a timecode at the stream's rate is said and ignored: the sound still syncs.
  const std::string ignored = "; ignored (placed by sound alone)";
  if (rate.num <= 0 || rate.den <= 0) {
    LogWarning(path.string() + ": timecode \"" + tag->value +
               "\": expected a video stream whose frame rate it counts, found none" + ignored);
    return std::nullopt;
  }
  AVTimecode avtc;
  const int rc = av_timecode_init_from_string(&avtc, rate, tag->value, nullptr);
  if (rc < 0) {
    LogWarning(path.string() + ": timecode \"" + tag->value + "\": expected HH:MM:SS:FF at " +
               FormatFixed(av_q2d(rate), 3) + " fps (" + AvError(rc) + ")" + ignored);
    return std::nullopt;
  }
  auto start_of = [&](const AVStream* st) {
    return st && st->start_time != AV_NOPTS_VALUE
               ? static_cast<double>(st->start_time) * av_q2d(st->time_base)
               : 0.0;
  };
  MediaTimecode tc;
  tc.source = "container";
  tc.label = tag->value;
  tc.frame_rate = av_q2d(rate);
  // The label names the first video frame; the sound starts where its stream starts beside it.
  tc.audio_start_s =
      static_cast<double>(avtc.start) / tc.frame_rate +
      (start_of(fmt->streams[audio]) - start_of(video >= 0 ? fmt->streams[video] : nullptr));
  // A camera jammed to a clock labels each frame by the frame it falls in, and its sound can
  // lead or lag its picture by a little: the audio is placed to within one frame, plus 5 ms.
  tc.tolerance_s = 1.0 / tc.frame_rate + 0.005;
  return tc;
}

bool MediaInfo::HasAudio() const {
  return std::any_of(streams.begin(), streams.end(),
                     [](const MediaStream& s) { return s.type == "audio"; });
}
bool MediaInfo::HasVideo() const {
  return std::any_of(streams.begin(), streams.end(),
                     [](const MediaStream& s) { return s.type == "video"; });
}

MediaInfo ProbeMedia(const std::filesystem::path& path) {
  const FormatContext fmt = OpenMedia(path);
  MediaInfo info;
  info.container = fmt->iformat && fmt->iformat->name ? fmt->iformat->name : "";
  if (fmt->duration != AV_NOPTS_VALUE && fmt->duration > 0)
    info.duration_s = static_cast<double>(fmt->duration) / AV_TIME_BASE;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  info.bytes = ec ? 0 : static_cast<int64_t>(size);
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    const AVStream* st = fmt->streams[i];
    const AVCodecParameters* p = st->codecpar;
    MediaStream s;
    s.index = static_cast<int>(i);
    const char* type = av_get_media_type_string(p->codec_type);
    s.type = type ? type : "unknown";
    s.codec = avcodec_get_name(p->codec_id);
    if (p->codec_id == AV_CODEC_ID_NONE && p->codec_tag != 0) {  // e.g. a MOV timecode track
      char tag[AV_FOURCC_MAX_STRING_SIZE] = {};
      s.codec = av_fourcc_make_string(tag, p->codec_tag);
    }
    if (p->codec_type == AVMEDIA_TYPE_VIDEO) {
      s.width = p->width;
      s.height = p->height;
      if (st->avg_frame_rate.num > 0 && st->avg_frame_rate.den > 0)
        s.frame_rate = av_q2d(st->avg_frame_rate);
    } else if (p->codec_type == AVMEDIA_TYPE_AUDIO) {
      s.sample_rate_hz = p->sample_rate;
      s.channels = p->ch_layout.nb_channels;
    }
    if (st->duration != AV_NOPTS_VALUE && st->duration > 0)
      s.duration_s = static_cast<double>(st->duration) * av_q2d(st->time_base);
    info.streams.push_back(std::move(s));
  }
  info.timecode = ReadMediaTimecode(path);
  return info;
}

}  // namespace facemo
