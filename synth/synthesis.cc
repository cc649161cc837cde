#include "synth/synthesis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"

namespace facemo::synth {

SpeechResult SynthesizeSpeech(const learn::CoarticulationModel& coart,
                              const learn::KeyVisemes& keys, const std::vector<TimedLabel>& phones,
                              double rate_hz, int64_t frames) {
  if (phones.empty()) throw Error("synthesis: no phones");
  if (!(rate_hz > 0) || frames <= 0) throw Error("synthesis: no frames to make");
  const learn::KeyViseme* silence = keys.ForPhone("sil");
  SpeechResult r;
  std::vector<Eigen::VectorXd> offsets;
  for (const auto& p : phones) {
    const learn::KeyViseme* k = keys.ForPhone(p.label);
    if (k == nullptr) {
      if (silence == nullptr) {
        throw Error("synthesis: no key viseme for '" + p.label + "' and none for silence");
      }
      if (std::find(r.missing_visemes.begin(), r.missing_visemes.end(), p.label) ==
          r.missing_visemes.end()) {
        r.missing_visemes.push_back(p.label);
      }
      k = silence;
    }
    offsets.push_back(k->mean_mm - keys.neutral_mean_mm);
  }
  std::vector<double> times(static_cast<size_t>(frames));
  for (int64_t f = 0; f < frames; ++f) times[static_cast<size_t>(f)] = f / rate_hz;
  r.markers_mm = coart.Synthesize(phones, offsets, times, &r.stats);
  r.markers_mm.colwise() += keys.neutral_mean_mm;
  return r;
}

SpeechResult SynthesizeSpeech(const learn::CoartFile& coart, learn::CoartKind kind,
                              const learn::KeyVisemes& keys, const std::vector<TimedLabel>& phones,
                              double rate_hz, int64_t frames) {
  SpeechResult r = SynthesizeSpeech(coart.deng2006, keys, phones, rate_hz, frames);
  std::vector<double> times(static_cast<size_t>(frames));
  for (int64_t f = 0; f < frames; ++f) times[static_cast<size_t>(f)] = f / rate_hz;
  // The paper's model meets the lip contacts by a smooth correction (learn/contact.h), the
  // learned one inside its generation.
  if (coart.contacts)
    if (const auto c = coart.contacts->OnSensors(keys.markers))
      learn::ApplyContacts(c->Pins(phones, times), rate_hz, c->options.reach_s, &r.markers_mm);
  if (kind == learn::CoartKind::kDeng2006) return r;
  const Eigen::MatrixXd learned = coart.SynthesizeLearned(phones, times);
  for (size_t k = 0; k < keys.markers.size(); ++k) {
    const auto it = std::find(coart.markers.begin(), coart.markers.end(), keys.markers[k]);
    if (it == coart.markers.end()) continue;
    const auto row = static_cast<Eigen::Index>(3 * (it - coart.markers.begin()));
    r.markers_mm.middleRows(static_cast<Eigen::Index>(3 * k), 3) = learned.middleRows(row, 3);
    ++r.learned_markers;
  }
  return r;
}

Eigen::MatrixXd PatchSample(const std::vector<Eigen::MatrixXd>& inputs, int64_t frames,
                            const PatchOptions& o, PatchStats* stats) {
  if (o.patch < 2 || o.boundary < 1 || o.boundary >= o.patch) {
    throw Error("patch sampling: expected 1 <= boundary < patch");
  }
  // Candidate patch starts: windows of `patch` finite samples.
  struct Window {
    const Eigen::MatrixXd* curve;
    Eigen::Index start;
  };
  std::vector<Window> windows;
  Eigen::Index dims = -1;
  for (const auto& c : inputs) {
    if (dims < 0) dims = c.rows();
    if (c.rows() != dims) throw Error("patch sampling: curves of different dimensions");
    Eigen::Index run = 0;
    for (Eigen::Index f = 0; f < c.cols(); ++f) {
      run = c.col(f).allFinite() ? run + 1 : 0;
      if (run >= o.patch) windows.push_back({&c, f - o.patch + 1});
    }
  }
  if (windows.empty()) {
    throw Error("patch sampling: no stretch of " + std::to_string(o.patch) +
                " known samples in the expression's curves");
  }
  std::mt19937_64 rng(o.seed);
  PatchStats st;
  Eigen::MatrixXd out(dims, frames);
  std::uniform_int_distribution<size_t> any(0, windows.size() - 1);
  const Window* previous = &windows[any(rng)];
  Eigen::Index filled = std::min<Eigen::Index>(o.patch, frames);
  out.leftCols(filled) = previous->curve->block(0, previous->start, dims, filled);
  st.patches = 1;
  const int b = o.boundary;
  // A window continuing the previous patch's stretch of its curve (within the boundary zone of
  // the natural continuation) would copy the training curve for longer than a patch: such
  // windows are taken only when there is nothing else at all.
  // Windows are stored curve by curve with increasing starts, so those continuing the previous
  // patch form one index range [excluded_lo, excluded_hi), found by binary search in its curve.
  size_t excluded_lo = 0, excluded_hi = 0;
  auto exclude_continuations = [&] {
    const Eigen::Index c = previous->start + o.patch - b;
    const auto same = [&](const Window& w) { return w.curve == previous->curve; };
    const size_t at = static_cast<size_t>(previous - windows.data());
    size_t first = at, last = at + 1;
    while (first > 0 && same(windows[first - 1])) --first;
    while (last < windows.size() && same(windows[last])) ++last;
    const auto begin = windows.begin() + static_cast<std::ptrdiff_t>(first);
    const auto end = windows.begin() + static_cast<std::ptrdiff_t>(last);
    const auto lo = std::lower_bound(begin, end, c - b,
                                     [](const Window& w, Eigen::Index v) { return w.start < v; });
    const auto hi = std::upper_bound(lo, end, c + b,
                                     [](Eigen::Index v, const Window& w) { return v < w.start; });
    excluded_lo = static_cast<size_t>(lo - windows.begin());
    excluded_hi = static_cast<size_t>(hi - windows.begin());
  };
  // Every window's first `b` samples, one column each, with their squared norms: the distance
  // of all windows to the output's tail is then one matrix-vector product per patch.
  // Single precision: the product is memory-bound, and distances are compared against a
  // tolerance of a few per cent.
  const Eigen::Index zone = dims * b;
  Eigen::MatrixXf starts(zone, static_cast<Eigen::Index>(windows.size()));
  for (size_t w = 0; w < windows.size(); ++w)
    for (Eigen::Index k = 0; k < b; ++k)
      starts.col(static_cast<Eigen::Index>(w)).segment(k * dims, dims) =
          windows[w].curve->col(windows[w].start + k).cast<float>();
  const Eigen::VectorXf norms = starts.colwise().squaredNorm().transpose();
  while (filled < frames) {
    // The last `b` output samples against each window's first `b`.
    const Eigen::MatrixXd tail = out.block(0, filled - b, dims, b);
    const double magnitude = std::sqrt(tail.squaredNorm() / b) + 1e-9;
    const Eigen::VectorXf t = Eigen::Map<const Eigen::VectorXd>(tail.data(), zone).cast<float>();
    const Eigen::VectorXf cross = starts.transpose() * t;
    const double tt = t.squaredNorm();
    // Squared distances times b, compared against (tol * magnitude)^2 * b: no square roots.
    std::vector<double> dist(windows.size());
    for (size_t w = 0; w < windows.size(); ++w) {
      const auto i = static_cast<Eigen::Index>(w);
      dist[w] = std::max(0.0, norms(i) - 2.0 * cross(i) + tt);
    }
    exclude_continuations();
    const bool others = excluded_hi - excluded_lo < windows.size();
    auto eligible = [&](size_t w) { return !others || w < excluded_lo || w >= excluded_hi; };
    // The tolerance grows by `relax` until the nearest eligible window qualifies (the paper's
    // future work: relax instead of getting stuck); found from that window's distance directly.
    double nearest = std::numeric_limits<double>::infinity();
    for (size_t w = 0; w < windows.size(); ++w)
      if (eligible(w)) nearest = std::min(nearest, dist[w]);
    nearest = std::sqrt(nearest / b);
    double tol = o.tolerance;
    while (nearest > tol * magnitude) {
      tol *= o.relax;
      ++st.relaxations;
    }
    const double limit = (tol * magnitude) * (tol * magnitude) * b;
    std::vector<size_t> ok;
    for (size_t w = 0; w < windows.size(); ++w)
      if (dist[w] <= limit && eligible(w)) ok.push_back(w);
    st.max_tolerance = std::max(st.max_tolerance, tol);
    const Window& w = windows[ok[std::uniform_int_distribution<size_t>(0, ok.size() - 1)(rng)]];
    previous = &w;
    // Blend the boundary zones (linear cross-fade), then copy the rest of the patch.
    for (int k = 0; k < b; ++k) {
      const double a = (k + 1.0) / (b + 1.0);
      out.col(filled - b + k) = (1 - a) * out.col(filled - b + k) + a * w.curve->col(w.start + k);
    }
    const Eigen::Index n = std::min<Eigen::Index>(o.patch - b, frames - filled);
    out.block(0, filled, dims, n) = w.curve->block(0, w.start + b, dims, n);
    filled += n;
    ++st.patches;
  }
  if (stats) *stats = st;
  return out;
}

Eigen::MatrixXd ExpressionDisplacements(const learn::ExpressionSpace& space,
                                        const std::string& expression,
                                        const std::vector<std::string>& markers, int64_t frames,
                                        const PatchOptions& o, PatchStats* stats,
                                        Eigen::MatrixXd* curve_out) {
  auto it = space.expressions.find(expression);
  if (it == space.expressions.end()) {
    std::string names;
    for (const auto& [n, c] : space.expressions) names += (names.empty() ? "" : ", ") + n;
    throw Error("expression: expected one of " + names + ", found '" + expression + "'");
  }
  std::vector<Eigen::MatrixXd> inputs;
  for (const auto& c : it->second) inputs.push_back(c.coefficients);
  const Eigen::MatrixXd curve = PatchSample(inputs, frames, o, stats);
  if (curve_out) *curve_out = curve;
  Eigen::MatrixXd out =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(3 * markers.size()), frames);
  std::vector<int> where(space.markers.size(), -1);
  for (size_t m = 0; m < space.markers.size(); ++m) {
    auto f = std::find(markers.begin(), markers.end(), space.markers[m]);
    if (f != markers.end()) where[m] = static_cast<int>(f - markers.begin());
  }
  for (int64_t f = 0; f < frames; ++f) {
    const Eigen::VectorXd d = space.Displacement(curve.col(f));
    for (size_t m = 0; m < space.markers.size(); ++m) {
      if (where[m] >= 0) {
        out.block<3, 1>(3 * where[m], f) = d.segment<3>(static_cast<Eigen::Index>(3 * m));
      }
    }
  }
  return out;
}

Eigen::MatrixXd BlendshapeWeights(const learn::RbfModel& rbf,
                                  const std::vector<std::string>& markers,
                                  const Eigen::MatrixXd& markers_mm) {
  std::vector<Eigen::Index> rows;
  for (const auto& label : rbf.markers) {
    auto it = std::find(markers.begin(), markers.end(), label);
    if (it == markers.end()) {
      throw Error("blendshape mapping: the RBF model needs marker " + label +
                  ", which the synthesis does not have");
    }
    rows.push_back(3 * (it - markers.begin()));
  }
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rbf.blendshapes.size()), markers_mm.cols());
  Eigen::VectorXd x(static_cast<Eigen::Index>(3 * rows.size()));
  for (Eigen::Index f = 0; f < markers_mm.cols(); ++f) {
    for (size_t m = 0; m < rows.size(); ++m) {
      x.segment<3>(static_cast<Eigen::Index>(3 * m)) = markers_mm.block<3, 1>(rows[m], f);
    }
    out.col(f) = rbf.PredictMarkers(x);
  }
  return out;
}

}  // namespace facemo::synth
