#include "eval/evaluation.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <optional>
#include <random>
#include <thread>

#include "core/error.h"
#include "core/numbers.h"
#include "eval/same_words.h"

namespace facemo::eval {
namespace {

using learn::NearestFrame;
using learn::PhoneMiddle;

// The test take's phones that have a key shape, with their keys.
void KnownPhones(const learn::LipTake& take, const KeyShapes& keys, UnseenPolicy policy,
                 std::vector<TimedLabel>* phones, std::vector<Eigen::VectorXd>* shapes) {
  Eigen::VectorXd mean;
  if (policy == UnseenPolicy::kMeanKey && !keys.empty()) {
    mean = Eigen::VectorXd::Zero(keys.begin()->second.size());
    for (const auto& [l, k] : keys) mean += k / static_cast<double>(keys.size());
  }
  const KeyShapes::const_iterator pause = keys.count("sp") ? keys.find("sp") : keys.find("sil");
  for (const auto& p : take.phones) {
    const auto it = keys.find(p.label);
    if (it == keys.end()) {
      if (policy == UnseenPolicy::kMeanKey && mean.size()) {
        phones->push_back(p);
        shapes->push_back(mean);
      } else if (policy == UnseenPolicy::kPauseKey && pause != keys.end()) {
        phones->push_back(p);
        shapes->push_back(pause->second);
      }
      continue;
    }
    phones->push_back(p);
    shapes->push_back(it->second);
  }
}

}  // namespace

const char* MethodName(Method m) {
  switch (m) {
    case Method::kDeng2006:
      return "deng2006";
    case Method::kTrajectory:
      return "trajectory";
    case Method::kWindow:
      return "window";
    case Method::kFusion:
      return "fusion";
    case Method::kLinear:
      return "linear";
    case Method::kCosine:
      return "cosine";
    case Method::kDominance:
      return "dominance";
  }
  return "?";
}

Eigen::MatrixXd SynthesizeTake(Method method, const learn::LipTake& take, const KeyShapes& keys,
                               const TrainedModels& models, learn::SynthesisStats* stats,
                               UnseenPolicy unseen) {
  const learn::CoarticulationModel* coart = models.deng2006;
  const DominanceModel* dom = models.dominance;
  if (method == Method::kTrajectory || method == Method::kWindow || method == Method::kFusion) {
    // Their own targets; a phone no train take shows backs off through its viseme class, and
    // under kSkip an unseen pause (no class to back off to) is left out as for the key-shape
    // methods (learn/lip_take.h ContextPhones).
    const std::vector<double> times = learn::FrameTimes(take);
    const bool skip = unseen == UnseenPolicy::kSkip;
    auto run = [&](const auto& model) -> Eigen::MatrixXd {
      if (skip) return learn::SynthesizeContext(model, take.phones, keys, times, models.contacts);
      if (!models.contacts) return model.Synthesize(take.phones, times);
      return learn::SynthesizePinned(model, take.phones, times,
                                     models.contacts->Pins(take.phones, times),
                                     models.contacts->options.reach_s);
    };
    if (method == Method::kWindow) {
      if (models.window == nullptr) throw Error("evaluation: no window model");
      return run(*models.window);
    }
    if (method == Method::kFusion) {
      if (models.fusion == nullptr) throw Error("evaluation: no fusion model");
      return run(*models.fusion);
    }
    if (models.trajectory == nullptr) throw Error("evaluation: no trajectory model");
    return run(*models.trajectory);
  }
  if (method == Method::kDominance && dom == nullptr) throw Error("evaluation: no dominance model");
  std::vector<TimedLabel> phones;
  std::vector<Eigen::VectorXd> shapes;
  KnownPhones(take, keys, unseen, &phones, &shapes);
  const Eigen::Index n = take.frames.cols(), d = take.frames.rows();
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(d, n, std::nan(""));
  if (phones.empty()) return out;
  std::vector<double> mid;
  for (const auto& p : phones) mid.push_back(PhoneMiddle(p));
  if (method == Method::kDeng2006) {
    if (coart == nullptr) throw Error("evaluation: no learned model");
    std::vector<Eigen::VectorXd> offsets;
    for (const auto& s : shapes) offsets.push_back(s - coart->pca.mean);
    std::vector<double> times(static_cast<size_t>(n));
    for (Eigen::Index f = 0; f < n; ++f) times[static_cast<size_t>(f)] = f / take.rate_hz;
    out = coart->Synthesize(phones, offsets, times, stats);
    out.colwise() += coart->pca.mean;
    if (models.contacts)
      learn::ApplyContacts(models.contacts->Pins(take.phones, times), take.rate_hz,
                           models.contacts->options.reach_s, &out);
    return out;
  }
  for (Eigen::Index f = 0; f < n; ++f) {
    const double t = f / take.rate_hz;
    if (method == Method::kDominance) {
      Eigen::VectorXd acc = Eigen::VectorXd::Zero(d);
      double w = 0;
      for (size_t i = 0; i < phones.size(); ++i) {
        const auto a = dom->alpha.find(phones[i].label);
        const double alpha = a == dom->alpha.end() ? 1.0 : a->second;
        const double di = alpha * std::exp(-dom->theta * std::pow(std::abs(t - mid[i]), dom->c));
        acc += di * shapes[i];
        w += di;
      }
      out.col(f) = w > 1e-300 ? Eigen::VectorXd(acc / w) : shapes.front();
      continue;
    }
    if (t <= mid.front()) {
      out.col(f) = shapes.front();
      continue;
    }
    if (t >= mid.back()) {
      out.col(f) = shapes.back();
      continue;
    }
    const size_t i =
        static_cast<size_t>(std::upper_bound(mid.begin(), mid.end(), t) - mid.begin() - 1);
    const double span = mid[i + 1] - mid[i];
    double u = span > 0 ? (t - mid[i]) / span : 0.0;
    if (method == Method::kCosine) u = 0.5 - 0.5 * std::cos(M_PI * u);
    out.col(f) = (1 - u) * shapes[i] + u * shapes[i + 1];
  }
  return out;
}

LipFrame LipFrame::Of(const std::vector<std::string>& sensors, int vertical_axis, int forward_axis,
                      PhoneSet phone_set) {
  LipFrame f;
  f.upper = learn::SensorIndex(sensors, "UL"), f.lower = learn::SensorIndex(sensors, "LL");
  f.left_corner = learn::SensorIndex(sensors, "LCL");
  f.right_corner = learn::SensorIndex(sensors, "LCR");
  f.vertical_axis = vertical_axis, f.forward_axis = forward_axis;
  f.phone_set = phone_set;
  return f;
}

const std::vector<std::string>& PhoneClassNames() {
  static const std::vector<std::string> names = {"bilabial_aperture", "rounded_protrusion",
                                                 "open_aperture", "spread_width",
                                                 "labiodental_lift"};
  return names;
}

namespace {

// The class (index into PhoneClassNames) of a phone, or -1.
int PhoneClassOf(const std::string& label, PhoneSet set) {
  const std::string p = ToArpabet(set, label).value_or("");
  if (p == "P" || p == "B" || p == "M") return 0;
  if (p == "UW" || p == "W") return 1;
  if (p == "AA" || p == "AE" || p == "AH" || p == "AO" || p == "AW" || p == "AY") return 2;
  if (p == "IY") return 3;
  if (p == "F" || p == "V") return 4;
  return -1;
}

// The measure of class `c` in frame column `x` (NaN when the setting lacks its sensors).
double ClassMeasure(int c, const LipFrame& lips, const Eigen::Ref<const Eigen::VectorXd>& x) {
  auto at = [&](int sensor) { return x.segment<3>(3 * sensor); };
  if (c == 0 || c == 2) {
    if (lips.upper < 0 || lips.lower < 0) return std::nan("");
    return (at(lips.upper) - at(lips.lower)).norm();
  }
  if (c == 1) {
    if (lips.upper < 0 || lips.lower < 0) return std::nan("");
    return 0.5 * (at(lips.upper)(lips.forward_axis) + at(lips.lower)(lips.forward_axis));
  }
  if (c == 4) {
    if (lips.lower < 0) return std::nan("");
    return at(lips.lower)(lips.vertical_axis);
  }
  if (lips.left_corner < 0 || lips.right_corner < 0) return std::nan("");
  return (at(lips.left_corner) - at(lips.right_corner)).norm();
}

}  // namespace

Score ScoreTake(const learn::LipTake& truth, const Eigen::MatrixXd& synth, const LipFrame* lips) {
  Score s;
  if (truth.phones.empty()) return s;
  const double t0 = PhoneMiddle(truth.phones.front()), t1 = PhoneMiddle(truth.phones.back());
  const Eigen::Index sensors = truth.frames.rows() / 3;
  s.sensor_rmse_mm.assign(static_cast<size_t>(sensors), 0.0);
  double sq = 0, vsq = 0;
  int64_t vcount = 0;
  std::vector<bool> scored(static_cast<size_t>(truth.frames.cols()), false);
  for (Eigen::Index f = 0; f < truth.frames.cols(); ++f) {
    const double t = f / truth.rate_hz;
    if (t < t0 - 1e-9 || t > t1 + 1e-9 || !truth.valid[static_cast<size_t>(f)] ||
        !synth.col(f).allFinite())
      continue;
    scored[static_cast<size_t>(f)] = true;
    ++s.frames;
    for (Eigen::Index k = 0; k < sensors; ++k) {
      const double e =
          (synth.block<3, 1>(3 * k, f) - truth.frames.block<3, 1>(3 * k, f)).squaredNorm();
      sq += e;
      s.sensor_rmse_mm[static_cast<size_t>(k)] += e;
    }
    if (f > 0 && scored[static_cast<size_t>(f - 1)]) {
      const Eigen::VectorXd vt = (truth.frames.col(f) - truth.frames.col(f - 1)) * truth.rate_hz;
      const Eigen::VectorXd vs = (synth.col(f) - synth.col(f - 1)) * truth.rate_hz;
      vsq += (vs - vt).squaredNorm() / static_cast<double>(sensors);
      ++vcount;
    }
  }
  if (s.frames == 0) return s;
  s.rmse_mm = std::sqrt(sq / (static_cast<double>(s.frames) * static_cast<double>(sensors)));
  for (auto& v : s.sensor_rmse_mm) v = std::sqrt(v / s.frames);
  s.velocity_rmse_mm_s = vcount ? std::sqrt(vsq / static_cast<double>(vcount)) : 0.0;
  // Pearson correlation per coordinate over the scored frames, averaged.
  double corr = 0;
  int dims = 0;
  for (Eigen::Index r = 0; r < truth.frames.rows(); ++r) {
    double ma = 0, mb = 0;
    for (Eigen::Index f = 0; f < truth.frames.cols(); ++f)
      if (scored[static_cast<size_t>(f)]) ma += truth.frames(r, f), mb += synth(r, f);
    ma /= s.frames, mb /= s.frames;
    double ab = 0, aa = 0, bb = 0;
    for (Eigen::Index f = 0; f < truth.frames.cols(); ++f) {
      if (!scored[static_cast<size_t>(f)]) continue;
      const double a = truth.frames(r, f) - ma, b = synth(r, f) - mb;
      ab += a * b, aa += a * a, bb += b * b;
    }
    if (aa > 0 && bb > 0) corr += ab / std::sqrt(aa * bb), ++dims;
  }
  s.correlation = dims ? corr / dims : 0.0;
  // Per phone: the RMSE within its span.
  for (const auto& p : truth.phones) {
    double e = 0;
    int n = 0;
    for (int64_t f = NearestFrame(truth, p.start_s); f <= NearestFrame(truth, p.end_s); ++f) {
      if (!scored[static_cast<size_t>(f)]) continue;
      e += (synth.col(f) - truth.frames.col(f)).squaredNorm() / static_cast<double>(sensors);
      ++n;
    }
    if (n) s.worst_phones.emplace_back(p.label, std::sqrt(e / n));
  }
  std::sort(s.worst_phones.begin(), s.worst_phones.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  if (lips == nullptr) return s;
  for (const auto& p : truth.phones) {
    const int c = PhoneClassOf(p.label, lips->phone_set);
    if (c < 0) continue;
    const int64_t f = NearestFrame(truth, PhoneMiddle(p));
    if (!truth.valid[static_cast<size_t>(f)]) continue;
    const double r = ClassMeasure(c, *lips, truth.frames.col(f));
    const double y = ClassMeasure(c, *lips, synth.col(f));
    if (!std::isfinite(r) || !std::isfinite(y)) continue;
    ClassError& e = s.classes[PhoneClassNames()[static_cast<size_t>(c)]];
    e.abs_sum += std::abs(y - r), e.signed_sum += y - r, e.recorded_sum += r;
    ++e.count;
    if (c == 0 && std::isfinite(lips->closed_mm)) {
      ++e.judged;
      e.closed += y <= lips->closed_mm;
      e.recorded_closed += r <= lips->closed_mm;
    }
  }
  return s;
}

Score PoolScores(const std::vector<Score>& scores) {
  Score out;
  double sq = 0, vsq = 0, corr = 0;
  std::vector<double> sensor_sq;
  for (const Score& s : scores) {
    sq += s.rmse_mm * s.rmse_mm * s.frames;
    vsq += s.velocity_rmse_mm_s * s.velocity_rmse_mm_s * s.frames;
    corr += s.correlation * s.frames;
    out.frames += s.frames;
    sensor_sq.resize(std::max(sensor_sq.size(), s.sensor_rmse_mm.size()), 0.0);
    for (size_t k = 0; k < s.sensor_rmse_mm.size(); ++k)
      sensor_sq[k] += s.sensor_rmse_mm[k] * s.sensor_rmse_mm[k] * s.frames;
    out.worst_phones.insert(out.worst_phones.end(), s.worst_phones.begin(), s.worst_phones.end());
    for (const auto& [name, e] : s.classes) out.classes[name].Add(e);
  }
  if (out.frames) {
    out.rmse_mm = std::sqrt(sq / out.frames);
    out.velocity_rmse_mm_s = std::sqrt(vsq / out.frames);
    out.correlation = corr / out.frames;
    for (double v : sensor_sq) out.sensor_rmse_mm.push_back(std::sqrt(v / out.frames));
  }
  std::stable_sort(out.worst_phones.begin(), out.worst_phones.end(),
                   [](const auto& x, const auto& y) { return x.second > y.second; });
  out.worst_phones.resize(std::min<size_t>(5, out.worst_phones.size()));
  return out;
}

double DurationModel::Predict(const std::string& label, PhoneSet set) const {
  const auto p = phone_s.find(label);
  if (p != phone_s.end()) return p->second;
  const auto c = class_s.find(ArpabetClass(ToArpabet(set, label).value_or("")));
  return c != class_s.end() ? c->second : all_s;
}

DurationModel LearnDurations(const std::vector<learn::LipTake>& train, PhoneSet set) {
  std::map<std::string, std::pair<double, int>> phone, cls;
  double all = 0;
  int n = 0;
  for (const auto& t : train) {
    for (const auto& p : t.phones) {
      const double d = p.end_s - p.start_s;
      if (!(d > 0)) continue;
      auto& a = phone[p.label];
      a.first += d, ++a.second;
      auto& b = cls[ArpabetClass(ToArpabet(set, p.label).value_or(""))];
      b.first += d, ++b.second;
      all += d, ++n;
    }
  }
  DurationModel m;
  for (const auto& [k, v] : phone) m.phone_s[k] = v.first / v.second;
  for (const auto& [k, v] : cls) m.class_s[k] = v.first / v.second;
  if (n) m.all_s = all / n;
  return m;
}

learn::LipTake RetimeTake(const learn::LipTake& take, const DurationModel& model, PhoneSet set) {
  learn::LipTake out;
  out.name = take.name + " (predicted durations)";
  out.sentence = take.sentence, out.expression = take.expression, out.rate_hz = take.rate_hz;
  double t = take.phones.empty() ? 0.0 : take.phones.front().start_s;
  for (const auto& p : take.phones) {
    TimedLabel q = p;
    q.start_s = t;
    q.end_s = t += model.Predict(p.label, set);
    out.phones.push_back(q);
  }
  const auto n = static_cast<Eigen::Index>(std::ceil(t * take.rate_hz)) + 2;
  out.frames = Eigen::MatrixXd::Constant(take.frames.rows(), n, std::nan(""));
  out.valid.assign(static_cast<size_t>(n), true);
  return out;
}

Eigen::MatrixXd StretchOnto(const learn::LipTake& truth, const learn::LipTake& retimed,
                            const Eigen::MatrixXd& y) {
  Eigen::MatrixXd out =
      Eigen::MatrixXd::Constant(truth.frames.rows(), truth.frames.cols(), std::nan(""));
  if (truth.phones.empty() || retimed.phones.empty() || y.cols() < 2) return out;
  const double t0 = PhoneMiddle(truth.phones.front()), t1 = PhoneMiddle(truth.phones.back());
  const double p0 = PhoneMiddle(retimed.phones.front()), p1 = PhoneMiddle(retimed.phones.back());
  const double scale = t1 > t0 ? (p1 - p0) / (t1 - t0) : 1.0;
  for (Eigen::Index f = 0; f < truth.frames.cols(); ++f) {
    const double x = (p0 + (f / truth.rate_hz - t0) * scale) * retimed.rate_hz;
    const double k = std::clamp(std::floor(x), 0.0, static_cast<double>(y.cols() - 2));
    const double u = std::clamp(x - k, 0.0, 1.0);
    const auto i = static_cast<Eigen::Index>(k);
    out.col(f) = (1 - u) * y.col(i) + u * y.col(i + 1);
  }
  return out;
}

namespace {

double TrainError(const std::vector<learn::LipTake>& train, const KeyShapes& keys,
                  const DominanceModel& m) {
  double sq = 0, n = 0;
  for (const auto& t : train) {
    const Score s = ScoreTake(t, SynthesizeTake(Method::kDominance, t, keys, {.dominance = &m}));
    sq += s.rmse_mm * s.rmse_mm * s.frames;
    n += s.frames;
  }
  return n > 0 ? std::sqrt(sq / n) : 1e300;
}

}  // namespace

DominanceModel FitDominance(const std::vector<learn::LipTake>& train, const KeyShapes& keys) {
  DominanceModel best;
  double best_e = 1e300;
  for (double theta : {2.0, 4.0, 6.0, 8.0, 10.0, 13.0, 16.0, 20.0, 25.0, 32.0, 40.0, 50.0, 65.0,
                       80.0, 100.0, 130.0, 160.0}) {
    for (double c : {0.5, 0.75, 1.0, 1.25, 1.5, 2.0}) {
      DominanceModel m;
      m.theta = theta, m.c = c;
      const double e = TrainError(train, keys, m);
      if (e < best_e) best_e = e, best = m;
    }
  }
  // Per-phone dominance strength, two rounds of coordinate search.
  for (int round = 0; round < 2; ++round) {
    for (const auto& [label, shape] : keys) {
      for (double factor : {0.5, 0.7, 1.4, 2.0}) {
        DominanceModel m = best;
        const double a = m.alpha.count(label) ? m.alpha[label] : 1.0;
        m.alpha[label] = a * factor;
        const double e = TrainError(train, keys, m);
        if (e < best_e - 1e-9) best_e = e, best = m;
      }
    }
  }
  return best;
}

RatioInterval BootstrapRmseRatio(const std::vector<std::pair<double, double>>& a,
                                 const std::vector<std::pair<double, double>>& b, int resamples,
                                 uint64_t seed) {
  RatioInterval r;
  r.units = static_cast<int>(std::min(a.size(), b.size()));
  if (r.units == 0) return r;
  auto ratio = [&](const std::vector<size_t>& pick) {
    double sa = 0, fa = 0, sb = 0, fb = 0;
    for (size_t i : pick) sa += a[i].first, fa += a[i].second, sb += b[i].first, fb += b[i].second;
    return fa > 0 && fb > 0 && sb > 0 ? std::sqrt((sa / fa) / (sb / fb)) : std::nan("");
  };
  std::vector<size_t> all(static_cast<size_t>(r.units));
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  r.ratio = ratio(all);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> unit(0, all.size() - 1);
  std::vector<double> ratios;
  std::vector<size_t> pick(all.size());
  for (int k = 0; k < resamples; ++k) {
    for (auto& p : pick) p = unit(rng);
    const double v = ratio(pick);
    if (std::isfinite(v)) ratios.push_back(v);
  }
  if (ratios.empty()) return r;
  std::sort(ratios.begin(), ratios.end());
  auto at = [&](double q) {
    return ratios[std::min(ratios.size() - 1, static_cast<size_t>(q * ratios.size()))];
  };
  r.low = at(0.025), r.high = at(0.975);
  return r;
}

namespace {

constexpr Method kMethods[] = {Method::kDeng2006, Method::kTrajectory, Method::kWindow,
                               Method::kFusion,   Method::kLinear,     Method::kCosine,
                               Method::kDominance};

// One fold learned and scored: every method's score per test take, natural and predicted timing.
struct FoldResult {
  std::map<std::string, std::vector<Score>> natural, predicted;
  std::string learned, selection_folds;
  std::map<std::string, learn::CandidateScore> selection;
  learn::SynthesisStats learned_stats;
  DominanceModel dominance;
  std::vector<std::string> notes;
  learn::LipTake test;
  std::vector<std::string> tests;
  std::map<std::string, Eigen::MatrixXd> curves;
};

FoldResult EvaluateFold(const Setting& setting, const Fold& fold,
                        const learn::CoartOptions& options) {
  const auto& train = fold.train;
  const auto& test = fold.test;
  if (train.empty() || test.empty()) throw Error(setting.name + ": needs train and test takes");
  FoldResult r;
  const KeyShapes keys = PhoneMiddleKeyShapes(train);
  learn::CoarticulationModel coart = learn::LearnCoarticulation(train, options);
  coart.min_instances_diphone = setting.min_diphone;
  coart.min_instances_triphone = setting.min_triphone;
  r.dominance = FitDominance(train, keys);
  const learn::CoartSelection selection =
      learn::SelectCoartModel(train, options, setting.min_diphone, setting.min_triphone);
  const learn::TrajectoryOptions& trajectory_options = selection.trajectory;
  const learn::WindowOptions& window_options = selection.window;
  const Method learned = selection.kind == learn::CoartKind::kTrajectory ? Method::kTrajectory
                         : selection.kind == learn::CoartKind::kWindow   ? Method::kWindow
                         : selection.kind == learn::CoartKind::kFusion   ? Method::kFusion
                                                                         : Method::kDeng2006;
  r.learned = learn::CoartKindName(selection.kind);
  r.selection_folds = selection.folds;
  r.selection = selection.cv;
  const learn::TrajectoryModel trajectory = learn::LearnTrajectoryModel(train, trajectory_options);
  const learn::WindowModel window = learn::LearnWindowModel(train, window_options);
  const learn::FusionModel fusion =
      learn::FuseModels(train, trajectory, window, selection.fusion_kappa);
  r.notes.push_back("trajectory: shrinkage " + FormatFixed(trajectory_options.shrinkage, 2) +
                    ", window: ridge " + FormatFixed(window_options.ridge, 0) + ", fusion: kappa " +
                    FormatFixed(selection.fusion_kappa, 2) +
                    ", chosen by the same cross-validation on the train takes");
  std::optional<learn::ContactModel> contacts;
  LipFrame lips = setting.lips;
  // Learned whether or not the models are given them: the closure threshold scores every method.
  if (lips.upper >= 0 && lips.lower >= 0) {
    std::string warning;
    contacts = learn::LearnContactModel(
        train, learn::LipLandmarks{lips.upper, lips.lower, lips.vertical_axis, lips.phone_set},
        setting.contact_options, &warning);
    lips.closed_mm = contacts->closed_mm;
    r.notes.push_back("lip contacts: " + (warning.empty() ? contacts->Describe() : warning));
  }
  const TrainedModels models{&coart,       &trajectory,
                             &r.dominance, &window,
                             &fusion,      setting.contacts && contacts ? &*contacts : nullptr};
  const UnseenPolicy policy = setting.unseen;
  int unseen = 0;
  for (const auto& t : test)
    for (const auto& p : t.phones) unseen += keys.count(p.label) == 0;
  if (unseen)
    r.notes.push_back(std::to_string(unseen) +
                      " test phones have a label never seen in training: " +
                      (policy == UnseenPolicy::kSkip
                           ? "left out of every method's key sequence (interpolated across)"
                       : policy == UnseenPolicy::kMeanKey ? "given the mean key shape"
                                                          : "given the pause key shape"));
  const DurationModel durations = LearnDurations(train, setting.lips.phone_set);
  for (const auto& t : test) {
    const learn::LipTake retimed = RetimeTake(t, durations, setting.lips.phone_set);
    for (Method m : kMethods) {
      learn::SynthesisStats st;
      const Eigen::MatrixXd y = SynthesizeTake(m, t, keys, models, &st, policy);
      if (m == Method::kDeng2006) {
        r.learned_stats.triphones += st.triphones;
        r.learned_stats.diphones += st.diphones;
        r.learned_stats.cosine += st.cosine;
      }
      r.natural[MethodName(m)].push_back(ScoreTake(t, y, &lips));
      r.curves[MethodName(m)] = y;
      const Eigen::MatrixXd yp = SynthesizeTake(m, retimed, keys, models, nullptr, policy);
      r.predicted[MethodName(m)].push_back(ScoreTake(t, StretchOnto(t, retimed, yp), &lips));
    }
    // The reference where the train takes say the same words (not a method: no model).
    if (const auto y = SameWordsReference(t, train)) {
      r.natural[kSameWords].push_back(ScoreTake(t, *y, &lips));
      r.curves[kSameWords] = *y;
    }
    r.test = t;
    r.tests.push_back(t.name);
  }
  r.natural["learned"] = r.natural.at(MethodName(learned));
  r.predicted["learned"] = r.predicted.at(MethodName(learned));
  r.curves["learned"] = r.curves.at(MethodName(learned));
  return r;
}

}  // namespace

SettingResult EvaluateSetting(const Setting& setting, const learn::CoartOptions& options,
                              int threads) {
  if (setting.folds.empty()) throw Error(setting.name + ": no folds to evaluate");
  std::vector<FoldResult> folds(setting.folds.size());
  std::vector<std::exception_ptr> errors(folds.size());
  const unsigned workers =
      std::max(1u, std::min<unsigned>(threads > 0 ? static_cast<unsigned>(threads)
                                                  : std::thread::hardware_concurrency(),
                                      static_cast<unsigned>(folds.size())));
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t k; (k = next++) < folds.size();) {
      try {
        folds[k] = EvaluateFold(setting, setting.folds[k], options);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);

  SettingResult r;
  r.name = setting.name;
  r.description = setting.description;
  r.sensors = setting.sensors;
  r.lips = setting.lips;
  r.folds = setting.folds_description;
  std::map<std::string, std::vector<Score>> natural, predicted;
  std::map<std::string, int> chosen;
  std::map<std::string, std::pair<learn::CandidateScore, int>> selection;
  for (const FoldResult& f : folds) {
    for (const auto& [m, v] : f.natural) {
      natural[m].insert(natural[m].end(), v.begin(), v.end());
      for (const Score& s : v)
        r.units[m].push_back({s.rmse_mm * s.rmse_mm * s.frames, double(s.frames)});
    }
    for (const auto& [m, v] : f.predicted) {
      predicted[m].insert(predicted[m].end(), v.begin(), v.end());
      for (const Score& s : v)
        r.predicted_units[m].push_back({s.rmse_mm * s.rmse_mm * s.frames, double(s.frames)});
    }
    for (const auto& t : f.tests) r.unit_names.push_back(t);
    r.learned_per_fold.push_back(f.learned);
    ++chosen[f.learned];
    if (r.selection_folds.empty()) r.selection_folds = f.selection_folds;
    for (const auto& [m, e] : f.selection) {
      auto& [sum, n] = selection[m];
      sum.rmse_mm += e.rmse_mm * e.rmse_mm;
      sum.velocity_rmse_mm_s += e.velocity_rmse_mm_s * e.velocity_rmse_mm_s;
      sum.score_mm += e.score_mm * e.score_mm;
      ++n;
    }
    r.learned_stats.triphones += f.learned_stats.triphones;
    r.learned_stats.diphones += f.learned_stats.diphones;
    r.learned_stats.cosine += f.learned_stats.cosine;
    for (const auto& n : f.notes)
      if (std::find(r.notes.begin(), r.notes.end(), n) == r.notes.end()) r.notes.push_back(n);
  }
  // The same-words reference only where every test take has one (a subset would not pair).
  if (natural.count(kSameWords) && natural.at(kSameWords).size() != r.unit_names.size()) {
    natural.erase(kSameWords);
    r.units.erase(kSameWords);
  }
  for (const auto& [m, v] : natural) r.scores[m] = PoolScores(v);
  for (const auto& [m, v] : predicted) r.predicted[m] = PoolScores(v);
  for (const auto& [m, e] : selection) {  // RMS over the folds
    const auto& [sum, n] = e;
    r.selection[m] = {std::sqrt(sum.rmse_mm / n), std::sqrt(sum.velocity_rmse_mm_s / n),
                      std::sqrt(sum.score_mm / n)};
  }
  r.learned = std::max_element(chosen.begin(), chosen.end(), [](const auto& a, const auto& b) {
                return a.second < b.second;
              })->first;
  if (chosen.size() > 1) {
    std::string list;
    for (const auto& [m, n] : chosen)
      list += (list.empty() ? "" : ", ") + m + " in " + std::to_string(n) + " folds";
    r.notes.push_back("the cross-validation on each fold's train takes chose " + list +
                      "; 'learned' scores each fold with its own choice");
  }
  if (folds.size() > 1) r.selection_folds = "within each fold: " + r.selection_folds;
  r.dominance = folds.back().dominance;
  r.test = folds.back().test;
  r.curves = folds.back().curves;
  if (r.learned_stats.diphones + r.learned_stats.triphones == 0)
    r.notes.push_back(
        "no learned diphone or triphone model applied to the test phones: deng2006 fell back "
        "to cosine joins throughout");
  return r;
}

SettingResult Evaluate(const std::string& name, const std::vector<learn::LipTake>& train,
                       const std::vector<learn::LipTake>& test, const learn::CoartOptions& options,
                       int min_diphone, int min_triphone, UnseenPolicy unseen_policy) {
  Setting s;
  s.name = name;
  s.folds = {{train, test}};
  s.folds_description = "one split";
  s.min_diphone = min_diphone, s.min_triphone = min_triphone;
  s.unseen = unseen_policy;  // s.lips: no sensor names, so no phone classes
  return EvaluateSetting(s, options, 1);
}

}  // namespace facemo::eval
