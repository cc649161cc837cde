#include "preprocess/sync.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/media.h"
#include "core/numbers.h"
#include "core/options.h"
#include "core/wav.h"

namespace facemo::preprocess {
namespace {

// Weights of the bins of one spectrum (x: n complex values, OpenCV's CV_32FC2 layout).
std::vector<float> SnrWeights(const cv::Mat& x) {
  constexpr int kHalf = 8;
  constexpr double kFloorWeight = 10.0;
  const int bins = x.cols;
  const cv::Vec2f* v = x.ptr<cv::Vec2f>(0);
  std::vector<double> power(static_cast<size_t>(bins)), smooth(static_cast<size_t>(bins));
  for (int k = 0; k < bins; ++k)
    power[static_cast<size_t>(k)] =
        static_cast<double>(v[k][0]) * v[k][0] + static_cast<double>(v[k][1]) * v[k][1];
  double acc = 0.0;  // running sum over the window [k - kHalf, k + kHalf]
  for (int k = 0; k < std::min(bins, kHalf + 1); ++k) acc += power[static_cast<size_t>(k)];
  for (int k = 0; k < bins; ++k) {
    const int lo = std::max(0, k - kHalf), hi = std::min(bins - 1, k + kHalf);
    smooth[static_cast<size_t>(k)] = acc / (hi - lo + 1);
    if (k + kHalf + 1 < bins) acc += power[static_cast<size_t>(k + kHalf + 1)];
    if (k >= kHalf) acc -= power[static_cast<size_t>(k - kHalf)];
  }
  std::vector<double> sorted = smooth;
  std::nth_element(sorted.begin(), sorted.begin() + bins / 10, sorted.end());
  const double floor = std::max(sorted[static_cast<size_t>(bins / 10)], 1e-30);
  std::vector<float> w(static_cast<size_t>(bins));
  for (size_t k = 0; k < w.size(); ++k)
    w[k] = static_cast<float>(smooth[k] / (smooth[k] + kFloorWeight * floor));
  return w;
}

// GCC-PHAT of a (reference) and b: c[lag] peaks where b[n] ~ a[n + lag]. Returns the correlation
// for lags min_lag..max_lag (inclusive), index 0 = min_lag. FFTs by OpenCV (cv::dft), whose
// mixed-radix transform stays O(n log n) at every size (libavutil's av_tx of FFmpeg 5.1 falls back
// to a quadratic transform above 2^18 points).
std::vector<float> GccPhat(const float* a, size_t na, const float* b, size_t nb, int64_t min_lag,
                           int64_t max_lag) {
  const int n = cv::getOptimalDFTSize(static_cast<int>(na + nb));
  cv::Mat ta = cv::Mat::zeros(1, n, CV_32F), tb = cv::Mat::zeros(1, n, CV_32F);
  std::copy(a, a + na, ta.ptr<float>(0));
  std::copy(b, b + nb, tb.ptr<float>(0));
  cv::Mat fa, fb;
  cv::dft(ta, fa, cv::DFT_COMPLEX_OUTPUT);
  cv::dft(tb, fb, cv::DFT_COMPLEX_OUTPUT);
  // PHAT keeps only the phase of every bin; bins where either signal holds nothing but its noise
  // floor (speech recorded at 16 kHz has nothing above 8 kHz; mains hum lives in one file only)
  // would add random phases, so each bin is also weighted by an SNR estimate of both signals:
  // w = s / (s + kFloorWeight * floor), s the power smoothed over neighbouring bins, floor its
  // 10th percentile over the spectrum.
  const std::vector<float> wa = SnrWeights(fa), wb = SnrWeights(fb);
  cv::Vec2f* x = fa.ptr<cv::Vec2f>(0);
  const cv::Vec2f* y = fb.ptr<cv::Vec2f>(0);
  for (int k = 0; k < n; ++k) {
    std::complex<float> r =
        std::complex<float>(x[k][0], x[k][1]) * std::conj(std::complex<float>(y[k][0], y[k][1]));
    const float mag = std::abs(r);
    r = mag > 1e-20f ? r * (wa[static_cast<size_t>(k)] * wb[static_cast<size_t>(k)] / mag)
                     : std::complex<float>(0.0f, 0.0f);
    x[k] = cv::Vec2f(r.real(), r.imag());
  }
  cv::Mat corr;
  cv::dft(fa, corr, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  const float* cp = corr.ptr<float>(0);
  std::vector<float> out(static_cast<size_t>(max_lag - min_lag + 1));
  for (int64_t lag = min_lag; lag <= max_lag; ++lag) {
    const int64_t i = lag >= 0 ? lag : n + lag;
    out[static_cast<size_t>(lag - min_lag)] = (i >= 0 && i < n) ? cp[i] : 0.0f;
  }
  return out;
}

struct Peak {
  int64_t index = 0;
  double value = 0.0;
  double refined = 0.0;  // sub-sample position of the peak
};

// A GCC-PHAT correlation is band-limited, so it can be evaluated between its samples by sinc
// interpolation (Lanczos window, 16 lobes). A parabola through the three samples around the
// peak is biased by up to half a sample for PHAT's needle-sharp peaks; this is not.
double Interpolate(const std::vector<float>& c, double t) {
  constexpr int kLobes = 16;
  const int64_t centre = static_cast<int64_t>(std::floor(t));
  double s = 0.0;
  for (int64_t k = centre - kLobes + 1; k <= centre + kLobes; ++k) {
    if (k < 0 || k >= static_cast<int64_t>(c.size())) continue;
    const double x = t - static_cast<double>(k);
    const double w = std::fabs(x) < 1e-12 ? 1.0
                                          : kLobes * std::sin(M_PI * x) *
                                                std::sin(M_PI * x / kLobes) / (M_PI * M_PI * x * x);
    s += c[static_cast<size_t>(k)] * w;
  }
  return s;
}

double RefinePeak(const std::vector<float>& c, int64_t i) {
  double best_t = static_cast<double>(i), best = Interpolate(c, best_t);
  for (double step = 1.0 / 16; step > 1e-4; step /= 4) {
    const double centre = best_t;
    for (int k = -8; k <= 8; ++k) {
      const double t = centre + k * step;
      const double v = Interpolate(c, t);
      if (v > best) best = v, best_t = t;
    }
  }
  return best_t;
}

// The best peaks, each at least `separation` samples from a better one.
std::vector<Peak> Peaks(const std::vector<float>& c, int64_t separation, size_t count) {
  std::vector<Peak> peaks;
  std::vector<int64_t> order(c.size());
  for (size_t i = 0; i < c.size(); ++i) order[i] = static_cast<int64_t>(i);
  const size_t take = std::min(c.size(), static_cast<size_t>(4096));
  std::partial_sort(
      order.begin(), order.begin() + static_cast<long>(take), order.end(),
      [&](int64_t x, int64_t y) { return c[static_cast<size_t>(x)] > c[static_cast<size_t>(y)]; });
  for (size_t k = 0; k < take && peaks.size() < count; ++k) {
    const int64_t i = order[k];
    bool near = false;
    for (const Peak& p : peaks) near = near || std::llabs(p.index - i) < separation;
    if (near) continue;
    Peak p{i, c[static_cast<size_t>(i)], RefinePeak(c, i)};
    peaks.push_back(p);
  }
  return peaks;
}

std::vector<float> Decimate(const std::vector<float>& x, int factor) {
  // Boxcar average: a crude low-pass, enough for the coarse stage, which is refined after.
  std::vector<float> y(x.size() / static_cast<size_t>(factor));
  for (size_t i = 0; i < y.size(); ++i) {
    double s = 0.0;
    for (int k = 0; k < factor; ++k)
      s += x[i * static_cast<size_t>(factor) + static_cast<size_t>(k)];
    y[i] = static_cast<float>(s / factor);
  }
  return y;
}

// 1. Coarse: the whole of both at a low rate (at most ~2^23 points of FFT). Fills r.candidates
// and r.confidence; returns the decimation factor.
int CoarseStage(const std::vector<float>& ref, const std::vector<float>& other, int rate,
                const SyncOptions& o, SyncResult& r, Progress& progress) {
  const size_t total = ref.size() + other.size();
  int factor = 1;
  while (factor < 64 &&
         (total / static_cast<size_t>(factor) > (size_t{1} << 22) || rate / factor > 8000))
    factor *= 2;
  progress.Begin("sync: coarse", 1);
  const std::vector<float> rc = Decimate(ref, factor), oc = Decimate(other, factor);
  int64_t coarse_min = -static_cast<int64_t>(oc.size()) + 1;
  int64_t coarse_max = static_cast<int64_t>(rc.size()) - 1;
  if (std::isfinite(o.near_s)) {  // a prior: only lags near it (two coarse samples of slack)
    const double scale = static_cast<double>(rate) / factor;
    coarse_min = std::max(
        coarse_min, static_cast<int64_t>(std::floor((o.near_s - o.near_radius_s) * scale)) - 2);
    coarse_max = std::min(
        coarse_max, static_cast<int64_t>(std::ceil((o.near_s + o.near_radius_s) * scale)) + 2);
    if (coarse_min > coarse_max) {
      throw Error("sync: the searched offsets " + FormatFixed(o.near_s, 3) + " +- " +
                  FormatFixed(o.near_radius_s, 3) + " s leave no overlap of the two recordings");
    }
  }
  const std::vector<float> coarse =
      GccPhat(rc.data(), rc.size(), oc.data(), oc.size(), coarse_min, coarse_max);
  const int64_t separation =
      std::max<int64_t>(2, static_cast<int64_t>(0.005 * rate / factor));  // 5 ms
  const std::vector<Peak> peaks = Peaks(coarse, separation, 4);
  progress.End();
  if (peaks.empty() || peaks[0].value <= 0)
    throw Error("sync: no correlation peak (silent input?)");
  for (const Peak& p : peaks) {
    r.candidates.push_back(
        {(p.refined + static_cast<double>(coarse_min)) * factor / rate, p.value});
  }
  r.confidence = peaks.size() > 1 && peaks[1].value > 0 ? peaks[0].value / peaks[1].value : 1e9;
  return factor;
}

// 2. Fine: windows along OTHER at the full rate, each against the stretch of REF it should match
// (around the coarse offset, within the coarse stage's resolution and the drift allowed).
void FineWindows(const std::vector<float>& ref, const std::vector<float>& other, int rate,
                 const SyncOptions& o, int factor, SyncResult& r, Progress& progress) {
  const double coarse_offset = r.candidates[0].offset_s;
  const size_t win = std::min(other.size(), static_cast<size_t>(o.window_s * rate));
  const size_t span = other.size() - win;
  const size_t hop =
      std::max<size_t>(win / 8, 1);  // overlapping windows: more line points on short clips
  size_t count = span / hop + 1;
  count = std::min(count, static_cast<size_t>(o.max_windows));
  progress.Begin("sync: fine", static_cast<int64_t>(count));
  for (size_t w = 0; w < count; ++w) {
    const size_t start = count > 1 ? span * w / (count - 1) : 0;
    const double tau = (static_cast<double>(start) + 0.5 * static_cast<double>(win)) / rate;
    const double margin_s = 0.002 + 2.0 * factor / rate + o.max_drift_ppm * 1e-6 * tau;
    const int64_t margin = static_cast<int64_t>(std::ceil(margin_s * rate));
    const int64_t predicted =
        static_cast<int64_t>(std::llround(coarse_offset * rate)) + static_cast<int64_t>(start);
    const int64_t ref_lo = std::max<int64_t>(0, predicted - margin);
    const int64_t ref_hi = std::min<int64_t>(static_cast<int64_t>(ref.size()),
                                             predicted + static_cast<int64_t>(win) + margin);
    if (ref_hi - ref_lo < static_cast<int64_t>(win) / 2) {
      progress.Advance();
      continue;  // this window of OTHER lies outside REF
    }
    const int64_t min_lag = predicted - margin - ref_lo, max_lag = predicted + margin - ref_lo;
    const std::vector<float> c = GccPhat(ref.data() + ref_lo, static_cast<size_t>(ref_hi - ref_lo),
                                         other.data() + start, win, min_lag, max_lag);
    const std::vector<Peak> p = Peaks(c, std::max<int64_t>(2, rate / 1000), 2);
    progress.Advance();
    if (p.empty() || p[0].value <= 0) continue;
    SyncWindow sw;
    sw.other_time_s = tau;
    // REF sample of OTHER's window start, minus the window start: the local offset.
    sw.offset_s = (static_cast<double>(ref_lo) + static_cast<double>(min_lag) + p[0].refined -
                   static_cast<double>(start)) /
                  rate;
    sw.score = p.size() > 1 && p[1].value > 0 ? p[0].value / p[1].value : 1e9;
    r.windows.push_back(sw);
  }
  progress.End();
}

// 3. A robust weighted line through the confident windows: offset(tau) = a + b tau, drift = -b;
// without confident windows, the coarse offset.
void FitOffsetLine(int rate, SyncResult& r) {
  std::vector<SyncWindow*> good;
  for (auto& w : r.windows) {
    if (w.score >= 1.5) good.push_back(&w);
  }
  if (good.empty()) {
    r.offset_s = r.candidates[0].offset_s;
    return;
  }
  std::vector<bool> keep(good.size(), true);
  double a = good[0]->offset_s, b = 0.0;
  for (int iter = 0; iter < 4; ++iter) {
    double sw = 0, st = 0, so = 0, stt = 0, sto = 0;
    for (size_t i = 0; i < good.size(); ++i) {
      if (!keep[i]) continue;
      const double wgt = std::min(good[i]->score, 10.0);
      sw += wgt, st += wgt * good[i]->other_time_s, so += wgt * good[i]->offset_s;
      stt += wgt * good[i]->other_time_s * good[i]->other_time_s,
          sto += wgt * good[i]->other_time_s * good[i]->offset_s;
    }
    const double den = sw * stt - st * st;
    const double t_span = good.back()->other_time_s - good.front()->other_time_s;
    if (good.size() >= 3 && t_span >= 0.5 && den > 1e-12) {
      b = (sw * sto - st * so) / den;
      a = (so - b * st) / sw;
      r.drift_measured = true;
    } else {
      b = 0.0;
      a = so / sw;
      r.drift_measured = false;
    }
    // Drop windows more than 3 robust deviations (at least half a sample) off the line.
    std::vector<double> dev;
    for (size_t i = 0; i < good.size(); ++i)
      dev.push_back(std::fabs(good[i]->offset_s - (a + b * good[i]->other_time_s)));
    std::vector<double> sorted = dev;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                     sorted.end());
    const double limit = std::max(3.0 * 1.4826 * sorted[sorted.size() / 2], 0.5 / rate);
    for (size_t i = 0; i < good.size(); ++i) keep[i] = dev[i] <= limit;
  }
  for (size_t i = 0; i < good.size(); ++i) good[i]->used = keep[i];
  r.offset_s = a;
  r.drift_ppm = -b * 1e6;
  // Standard error of the slope from the residual scatter: sd / (sqrt(n) sd(tau)).
  double n = 0, mean_t = 0, ss_res = 0, ss_t = 0;
  for (size_t i = 0; i < good.size(); ++i) {
    if (keep[i]) n += 1, mean_t += good[i]->other_time_s;
  }
  mean_t /= std::max(n, 1.0);
  for (size_t i = 0; i < good.size(); ++i) {
    if (!keep[i]) continue;
    ss_res += std::pow(good[i]->offset_s - (a + b * good[i]->other_time_s), 2);
    ss_t += std::pow(good[i]->other_time_s - mean_t, 2);
  }
  if (r.drift_measured && n > 2 && ss_t > 0)
    r.drift_sd_ppm = std::sqrt(ss_res / (n - 2) / ss_t) * 1e6;
}

}  // namespace

void SyncOptions::Check() const {
  CheckRange("rate_hz", rate_hz, 4000, 192000, "Hz");
  CheckRange("window_s", window_s, 0.1, 30, "s");
  CheckRange("max_windows", max_windows, 1, 100000);
  CheckRange("max_drift_ppm", max_drift_ppm, 0, 10000, "ppm");
  CheckOption(!std::isinf(near_s), "near_s", near_s, "a finite offset in s, or NaN");
  if (std::isfinite(near_s))
    CheckOption(near_radius_s > 0 && near_radius_s <= 1e6, "near_radius_s", near_radius_s,
                "0 < s <= 1e6");
}

SyncResult SyncSignals(const std::vector<float>& ref, const std::vector<float>& other, int rate,
                       const SyncOptions& o, Progress& progress) {
  o.Check();
  if (ref.size() < 16 || other.size() < 16)
    throw Error("sync: both signals need audio (found " + std::to_string(ref.size()) + " and " +
                std::to_string(other.size()) + " samples)");
  SyncResult r;
  r.method = "gcc-phat";
  r.rate_hz = rate;
  r.ref_duration_s = static_cast<double>(ref.size()) / rate;
  r.other_duration_s = static_cast<double>(other.size()) / rate;
  const int factor = CoarseStage(ref, other, rate, o, r, progress);
  FineWindows(ref, other, rate, o, factor, r, progress);
  FitOffsetLine(rate, r);
  r.offset_samples = r.offset_s * rate;
  return r;
}

SyncResult SyncFiles(const std::filesystem::path& ref, const std::filesystem::path& other,
                     const SyncOptions& options, Progress& progress) {
  options.Check();
  SyncOptions o = options;
  std::optional<MediaTimecode> ref_tc, other_tc;
  if (o.use_timecode && !std::isfinite(o.near_s)) {  // a prior given by hand wins
    ref_tc = WithContext("reading REF", [&] { return ReadMediaTimecode(ref); });
    other_tc = WithContext("reading OTHER", [&] { return ReadMediaTimecode(other); });
  }
  std::optional<double> tc_offset;
  if (ref_tc && other_tc) tc_offset = other_tc->audio_start_s - ref_tc->audio_start_s;
  auto with_timecodes = [&](SyncResult r) {
    r.ref_timecode = ref_tc;
    r.other_timecode = other_tc;
    r.timecode_offset_s = tc_offset;
    return r;
  };
  // The offset the time references alone give (nothing correlated).
  auto by_timecode = [&](int rate_hz, double confidence, double ref_s, double other_s) {
    SyncResult r;
    r.method = "timecode";
    r.rate_hz = rate_hz;
    r.offset_s = *tc_offset;
    r.offset_samples = r.offset_s * rate_hz;
    r.confidence = confidence;
    r.ref_duration_s = ref_s;
    r.other_duration_s = other_s;
    return r;
  };
  // Two Broadcast WAVs that both carry a time reference: the rig's clock says it exactly.
  if (tc_offset && ref_tc->tolerance_s == 0 && other_tc->tolerance_s == 0) {
    const AudioInfo a = ReadAudioInfo(ref), b = ReadAudioInfo(other);
    return with_timecodes(by_timecode(a.sample_rate_hz, 1e9,
                                      static_cast<double>(a.frame_count) / a.sample_rate_hz,
                                      static_cast<double>(b.frame_count) / b.sample_rate_hz));
  }
  progress.Begin("decode", 2);
  const DecodedAudio a =
      WithContext("decoding REF", [&] { return DecodeAudio(ref, o.rate_hz, o.keep_codec_delay); });
  progress.Advance();
  const DecodedAudio b = WithContext(
      "decoding OTHER", [&] { return DecodeAudio(other, o.rate_hz, o.keep_codec_delay); });
  progress.End();
  auto finish = [&](SyncResult r) {
    r.ref_start_time_s = a.start_time_s;
    r.other_start_time_s = b.start_time_s;
    return with_timecodes(r);
  };
  if (!tc_offset) return finish(SyncSignals(a.samples, b.samples, o.rate_hz, o, progress));

  // A container timecode places OTHER to within a frame: the correlation searches only there
  // (a repeated line or a slate elsewhere in REF cannot win) and places it to a fraction of a
  // sample. When the sound does not confirm the timecode, the timecode alone is the answer.
  o.near_s = *tc_offset;
  o.near_radius_s = ref_tc->tolerance_s + other_tc->tolerance_s;
  const double ref_s = static_cast<double>(a.samples.size()) / o.rate_hz;
  const double other_s = static_cast<double>(b.samples.size()) / o.rate_hz;
  std::string why;
  if (*tc_offset - o.near_radius_s >= ref_s || *tc_offset + o.near_radius_s + other_s <= 0) {
    why = "the timecodes leave no overlap of the two recordings";
  } else {
    try {
      SyncResult r = SyncSignals(a.samples, b.samples, o.rate_hz, o, progress);
      const size_t used = static_cast<size_t>(std::count_if(
          r.windows.begin(), r.windows.end(), [](const SyncWindow& w) { return w.used; }));
      if (used > 0 && !r.ambiguous()) {
        r.method = "timecode+gcc-phat";
        return finish(r);
      }
      why = "the sound does not confirm it (confidence " + FormatFixed(r.confidence, 2) + ", " +
            std::to_string(used) + " windows)";
    } catch (const Error& e) {
      why = e.what();
    }
  }
  LogWarning(other.string() + ": placed by timecode alone, to within " +
             FormatFixed(o.near_radius_s * 1000.0, 1) + " ms: " + why);
  return finish(by_timecode(o.rate_hz, 0.0, ref_s, other_s));
}

nlohmann::json SyncToJson(const SyncResult& r, const std::filesystem::path& ref,
                          const std::filesystem::path& other) {
  nlohmann::json candidates = nlohmann::json::array(), windows = nlohmann::json::array();
  for (const auto& c : r.candidates)
    candidates.push_back({{"offset_s", c.offset_s}, {"score", c.score}});
  for (const auto& w : r.windows) {
    windows.push_back({{"other_time_s", w.other_time_s},
                       {"offset_s", w.offset_s},
                       {"score", w.score},
                       {"used", w.used}});
  }
  auto tc_json = [](const std::optional<MediaTimecode>& t) -> nlohmann::json {
    if (!t) return nullptr;
    return {{"source", t->source},
            {"label", t->label},
            {"frame_rate", t->frame_rate},
            {"audio_start_s", t->audio_start_s},
            {"tolerance_s", t->tolerance_s}};
  };
  nlohmann::json timecode = {{"ref", tc_json(r.ref_timecode)},
                             {"other", tc_json(r.other_timecode)},
                             {"offset_s", nullptr}};
  if (r.timecode_offset_s) timecode["offset_s"] = *r.timecode_offset_s;
  return {{"format", "facemo-sync"},
          {"version", 1},
          {"ref", ref.string()},
          {"other", other.string()},
          {"method", r.method},
          {"offset_s", r.offset_s},
          {"offset_samples", r.offset_samples},
          {"rate_hz", r.rate_hz},
          {"drift_ppm", r.drift_ppm},
          {"drift_measured", r.drift_measured},
          {"drift_sd_ppm", r.drift_sd_ppm},
          {"confidence", r.confidence},
          {"ambiguous", r.ambiguous()},
          {"candidates", candidates},
          {"windows", windows},
          {"ref_duration_s", r.ref_duration_s},
          {"ref_start_time_s", r.ref_start_time_s},
          {"other_start_time_s", r.other_start_time_s},
          {"other_duration_s", r.other_duration_s},
          {"timecode", timecode}};
}

SyncResult SyncFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonFields f(j, source);
  f.CheckVersion("facemo-sync", 1);
  SyncResult r;
  r.method = f.String("method", "gcc-phat");
  r.offset_s = f.Number("offset_s");
  r.rate_hz = static_cast<int>(f.Integer("rate_hz", 48000));
  r.offset_samples = f.Number("offset_samples", r.offset_s * r.rate_hz);
  r.drift_ppm = f.Number("drift_ppm", 0.0);
  r.drift_measured = f.Bool("drift_measured", false);
  r.drift_sd_ppm = f.Number("drift_sd_ppm", 0.0);
  r.confidence = f.Number("confidence", 0.0);
  r.ref_duration_s = f.Number("ref_duration_s", 0.0);
  r.other_duration_s = f.Number("other_duration_s", 0.0);
  if (f.Has("timecode")) {
    const JsonFields tc = f.Object("timecode");
    if (tc.Has("offset_s")) r.timecode_offset_s = tc.Number("offset_s");
    for (const char* side : {"ref", "other"}) {
      if (!tc.Has(side)) continue;
      const JsonFields t = tc.Object(side);
      MediaTimecode m;
      m.source = t.String("source");
      m.label = t.String("label", "");
      m.frame_rate = t.Number("frame_rate", 0.0);
      m.audio_start_s = t.Number("audio_start_s");
      m.tolerance_s = t.Number("tolerance_s", 0.0);
      (std::string(side) == "ref" ? r.ref_timecode : r.other_timecode) = m;
    }
  }
  return r;
}

}  // namespace facemo::preprocess
