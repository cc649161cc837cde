#include "learn/contact.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/numbers.h"
#include "learn/model_json.h"
#include "learn/pentadiagonal.h"

namespace facemo::learn {

LipLandmarks LipLandmarks::Of(const std::vector<std::string>& sensors, int vertical_axis,
                              PhoneSet phone_set) {
  LipLandmarks l;
  l.upper = SensorIndex(sensors, "UL"), l.lower = SensorIndex(sensors, "LL");
  l.vertical_axis = vertical_axis, l.phone_set = phone_set;
  return l;
}

int SensorIndex(const std::vector<std::string>& sensors, const std::string& name) {
  const auto it = std::find(sensors.begin(), sensors.end(), name);
  return it == sensors.end() ? -1 : static_cast<int>(it - sensors.begin());
}

void ContactOptions::Check() const {
  if (!(reach_s > 0 && reach_s <= 1))
    throw Error("contact options: reach_s must be in (0, 1] s, not " + std::to_string(reach_s));
}

bool IsBilabial(const std::string& label, PhoneSet set) {
  const std::string p = ToArpabet(set, label).value_or("");
  return p == "P" || p == "B" || p == "M";
}

namespace {

bool IsPause(const std::string& label, PhoneSet set) {
  const std::string p = ToArpabet(set, label).value_or(label);
  return p == "sil" || p == "sp" || p == "SIL" || p == "pau" || p == "#";
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double x = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<size_t>(std::floor(x));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (x - static_cast<double>(i)) * (v[j] - v[i]);
}

}  // namespace

std::string ContactModel::Describe() const {
  std::string s = source == "rest"
                      ? "closure " + FormatFixed(gap_mm, 2) +
                            " mm between UL and LL, the rest shape's (no P, B or M to learn from)"
                      : "closure " + FormatFixed(gap_mm, 2) + " mm between UL and LL (median of " +
                            std::to_string(bilabials) + " P B M middles), closed up to " +
                            FormatFixed(closed_mm, 2) + " mm (their 95th percentile)";
  std::string labiodental, rounding;
  for (const auto& t : shapes) {
    std::string& list = t.kind == "labiodental" ? labiodental : rounding;
    list += (list.empty() ? "" : " ") + t.phone;
  }
  if (!labiodental.empty()) s += "; the lower lip on the teeth at " + labiodental;
  if (!rounding.empty()) s += "; the lips rounded at " + rounding;
  return s;
}

double ContactModel::Aperture(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  return (x.segment<3>(3 * lips.upper) - x.segment<3>(3 * lips.lower)).norm();
}

std::optional<ContactModel> ContactModel::OnSensors(const std::vector<std::string>& sensors) const {
  ContactModel m = *this;
  m.lips = LipLandmarks::Of(sensors, lips.vertical_axis, lips.phone_set);
  if (!m.lips.Complete()) return std::nullopt;
  m.dimensions = static_cast<int>(3 * sensors.size());
  return m;
}

std::pair<int, int> ContactModel::Closed(const std::vector<TimedLabel>& phones,
                                         const std::vector<double>& times,
                                         const Eigen::MatrixXd& y) const {
  int middles = 0, closed = 0;
  for (const ContactPin& p : Pins(phones, times)) {
    if (p.functionals.rows() != 1) continue;  // a shape target's, not a closure's
    if (p.frame >= y.cols() || y.rows() != dimensions) continue;
    ++middles;
    closed += Aperture(y.col(p.frame)) <= closed_mm + 1e-9;
  }
  return {closed, middles};
}

namespace {

// The functionals of a shape target's kind (rows of coefficients on UL and LL).
void ShapeFunctionals(const std::string& kind, int vertical_axis, Eigen::MatrixX3d* upper,
                      Eigen::MatrixX3d* lower) {
  if (kind == "labiodental") {  // LL's position
    *upper = Eigen::MatrixX3d::Zero(3, 3);
    *lower = Eigen::MatrixX3d::Identity(3, 3);
    return;
  }
  // rounding: the lips' centre along the two axes off the vertical
  upper->resize(2, 3), lower->resize(2, 3);
  upper->setZero(), lower->setZero();
  int row = 0;
  for (int a = 0; a < 3; ++a) {
    if (a == vertical_axis) continue;
    (*upper)(row, a) = (*lower)(row, a) = 0.5;
    ++row;
  }
}

// The phones with a shape target of each kind the options ask for (ARPAbet).
std::vector<std::pair<std::string, std::string>> ShapePhones(const ContactOptions& o) {
  std::vector<std::pair<std::string, std::string>> out;
  if (o.labiodental)
    for (const char* p : {"F", "V"}) out.emplace_back(p, "labiodental");
  if (o.rounding)
    for (const char* p : {"UW", "W", "OW"}) out.emplace_back(p, "rounding");
  return out;
}

}  // namespace

void LearnShapeTargets(const std::vector<LipTake>& takes, ContactModel* m) {
  m->shapes.clear();
  for (const auto& [phone, kind] : ShapePhones(m->options)) {
    ShapeTarget t;
    t.phone = phone, t.kind = kind;
    ShapeFunctionals(kind, m->lips.vertical_axis, &t.upper, &t.lower);
    std::vector<std::vector<double>> values(static_cast<size_t>(t.upper.rows()));
    for (const auto& take : takes) {
      for (const auto& p : take.phones) {
        if (ToArpabet(m->lips.phone_set, p.label).value_or("") != phone) continue;
        const int64_t f = NearestFrame(take, PhoneMiddle(p));
        if (!take.valid[static_cast<size_t>(f)]) continue;
        const Eigen::Vector3d u = take.frames.block<3, 1>(3 * m->lips.upper, f);
        const Eigen::Vector3d l = take.frames.block<3, 1>(3 * m->lips.lower, f);
        for (Eigen::Index r = 0; r < t.upper.rows(); ++r)
          values[static_cast<size_t>(r)].push_back(t.upper.row(r).dot(u) + t.lower.row(r).dot(l));
        ++t.middles;
      }
    }
    if (t.middles < 3) continue;  // too few to know the speaker's shape
    t.target.resize(t.upper.rows());
    for (Eigen::Index r = 0; r < t.upper.rows(); ++r)
      t.target(r) = Quantile(values[static_cast<size_t>(r)], 0.5);
    m->shapes.push_back(std::move(t));
  }
}

ContactModel LearnContactModel(const std::vector<LipTake>& takes, const LipLandmarks& lips,
                               const ContactOptions& options, std::string* warning) {
  options.Check();
  if (!lips.Complete())
    throw Error("lip contacts: the markers have no UL and LL (the upper and lower lip)");
  ContactModel m;
  m.lips = lips, m.options = options;
  // The UL - LL vectors at the bilabial middles; without any, at the pauses' middles, and
  // without those, at every valid frame (the rest shape's gap).
  auto gap_at = [&](const LipTake& t, int64_t f) -> Eigen::Vector3d {
    return t.frames.block<3, 1>(3 * lips.upper, f) - t.frames.block<3, 1>(3 * lips.lower, f);
  };
  auto collect = [&](auto&& chosen) {
    std::vector<Eigen::Vector3d> v;
    for (const auto& t : takes) {
      if (m.dimensions == 0) m.dimensions = static_cast<int>(t.frames.rows());
      if (3 * std::max(lips.upper, lips.lower) + 3 > t.frames.rows())
        throw Error("lip contacts: take " + t.name + " has no sensor " +
                    std::to_string(std::max(lips.upper, lips.lower)));
      for (const auto& p : t.phones) {
        if (!chosen(p.label)) continue;
        const int64_t f = NearestFrame(t, PhoneMiddle(p));
        if (t.valid[static_cast<size_t>(f)]) v.push_back(gap_at(t, f));
      }
    }
    return v;
  };
  std::vector<Eigen::Vector3d> gaps =
      collect([&](const std::string& l) { return IsBilabial(l, lips.phone_set); });
  m.bilabials = static_cast<int>(gaps.size());
  m.source = "bilabials";
  if (gaps.empty()) {
    m.source = "rest";
    gaps = collect([&](const std::string& l) { return IsPause(l, lips.phone_set); });
    if (gaps.empty())
      for (const auto& t : takes)
        for (Eigen::Index f = 0; f < t.frames.cols(); ++f)
          if (t.valid[static_cast<size_t>(f)]) gaps.push_back(gap_at(t, f));
    if (gaps.empty()) throw Error("lip contacts: the training takes have no valid frame");
    if (warning)
      *warning =
          "the training takes have no P, B or M: the lips' closure is the gap of their rest shape "
          "(" +
          std::to_string(gaps.size()) + " frames), not one the speaker was seen to make";
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& g : gaps) mean += g;
  if (!(mean.norm() > 0)) mean = Eigen::Vector3d::Unit(lips.vertical_axis);
  m.direction = mean.normalized();
  std::vector<double> along, norm;
  for (const auto& g : gaps) along.push_back(m.direction.dot(g)), norm.push_back(g.norm());
  m.gap_mm = Quantile(along, 0.5);
  m.closed_mm = Quantile(norm, 0.95);
  LearnShapeTargets(takes, &m);
  return m;
}

std::vector<ContactPin> ContactModel::Pins(const std::vector<TimedLabel>& phones,
                                           const std::vector<double>& times) const {
  std::vector<ContactPin> pins;
  if (times.empty() || !lips.Complete() || dimensions <= 0) return pins;
  Eigen::MatrixXd row = Eigen::MatrixXd::Zero(1, dimensions);
  row.block<1, 3>(0, 3 * lips.upper) = direction.transpose();
  row.block<1, 3>(0, 3 * lips.lower) -= direction.transpose();
  for (const auto& p : phones) {
    const ShapeTarget* shape = nullptr;
    if (!IsBilabial(p.label, lips.phone_set)) {
      const std::string a = ToArpabet(lips.phone_set, p.label).value_or("");
      for (const auto& t : shapes)
        if (t.phone == a) shape = &t;
      if (shape == nullptr) continue;
    }
    const double mid = PhoneMiddle(p);
    if (mid < times.front() || mid > times.back()) continue;
    const auto it = std::lower_bound(times.begin(), times.end(), mid);
    Eigen::Index f = it - times.begin();
    if (f > 0 && (f == static_cast<Eigen::Index>(times.size()) ||
                  mid - times[static_cast<size_t>(f - 1)] < times[static_cast<size_t>(f)] - mid))
      --f;
    if (!pins.empty() && pins.back().frame == f) continue;  // two middles in one frame
    if (shape == nullptr) {
      pins.push_back({f, row, Eigen::VectorXd::Constant(1, gap_mm)});
      continue;
    }
    Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(shape->upper.rows(), dimensions);
    rows.middleCols<3>(3 * lips.upper) = shape->upper;
    rows.middleCols<3>(3 * lips.lower) += shape->lower;
    pins.push_back({f, rows, shape->target});
  }
  return pins;
}

double RateOf(const std::vector<double>& times) {
  if (times.size() < 2 || !(times.back() > times.front())) return 1.0;
  return static_cast<double>(times.size() - 1) / (times.back() - times.front());
}

void ApplyContacts(const std::vector<ContactPin>& pins, double rate_hz, double reach_s,
                   Eigen::MatrixXd* y) {
  if (pins.empty() || y->cols() == 0) return;
  const Eigen::Index n = y->cols(), d = y->rows();
  // Each pinned frame's least change that meets its functionals.
  Eigen::MatrixXd shift = Eigen::MatrixXd::Zero(d, n);
  std::vector<bool> pinned(static_cast<size_t>(n), false);
  for (const auto& p : pins) {
    if (p.frame < 0 || p.frame >= n || !y->col(p.frame).allFinite()) continue;
    const Eigen::MatrixXd& a = p.functionals;
    const Eigen::VectorXd r = p.target - a * y->col(p.frame);
    const Eigen::MatrixXd aat = a * a.transpose();
    const Eigen::VectorXd multipliers = aat.ldlt().solve(r);
    shift.col(p.frame).noalias() = a.transpose() * multipliers;
    pinned[static_cast<size_t>(p.frame)] = true;
  }
  // The correction c minimises sum c^2 + (reach / h)^4 sum (second difference of c)^2 with the
  // pinned frames held (a weight 1e8 times the rest): the same system for every coordinate.
  const double w = std::pow(reach_s * rate_hz, 4), big = 1e8 * (1 + 6 * w);
  Eigen::VectorXd a0 = Eigen::VectorXd::Ones(n), a1 = Eigen::VectorXd::Zero(n),
                  a2 = Eigen::VectorXd::Zero(n);
  for (Eigen::Index f = 1; f + 1 < n; ++f) {
    const double c[3] = {1, -2, 1};
    for (int u = 0; u < 3; ++u) a0(f - 1 + u) += w * c[u] * c[u];
    a1(f) += w * c[1] * c[0], a1(f + 1) += w * c[2] * c[1];
    a2(f + 1) += w * c[2] * c[0];
  }
  for (Eigen::Index f = 0; f < n; ++f)
    if (pinned[static_cast<size_t>(f)]) a0(f) += big;
  Pentadiagonal ldl;
  if (!ldl.Factor(a0, a1, a2)) throw Error("lip contacts: the correction is not positive definite");
  Eigen::VectorXd b(n), x(n);
  for (Eigen::Index j = 0; j < d; ++j) {
    for (Eigen::Index f = 0; f < n; ++f)
      b(f) = pinned[static_cast<size_t>(f)] ? big * shift(j, f) : 0.0;
    ldl.Solve(b, &x);
    for (Eigen::Index f = 0; f < n; ++f) (*y)(j, f) += x(f);
  }
}

namespace {

nlohmann::json ShapesToJson(const std::vector<ShapeTarget>& shapes) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& t : shapes) {
    auto rows = [](const Eigen::MatrixX3d& m) {
      nlohmann::json r = nlohmann::json::array();
      for (Eigen::Index i = 0; i < m.rows(); ++i)
        r.push_back(nlohmann::json::array({m(i, 0), m(i, 1), m(i, 2)}));
      return r;
    };
    a.push_back({{"phone", t.phone},
                 {"kind", t.kind},
                 {"upper", rows(t.upper)},
                 {"lower", rows(t.lower)},
                 {"target_mm", VectorToJson(t.target)},
                 {"middles", t.middles}});
  }
  return a;
}

}  // namespace

nlohmann::json ContactModel::ToJson() const {
  return {{"upper_sensor", lips.upper},
          {"lower_sensor", lips.lower},
          {"vertical_axis", lips.vertical_axis},
          {"phone_set", PhoneSetName(lips.phone_set)},
          {"dimensions", dimensions},
          {"direction", VectorToJson(Eigen::VectorXd(direction))},
          {"gap_mm", gap_mm},
          {"closed_mm", closed_mm},
          {"bilabials", bilabials},
          {"source", source},
          {"reach_s", options.reach_s},
          {"shapes", ShapesToJson(shapes)}};
}

ContactModel ContactModel::FromJson(const nlohmann::json& j, const std::string& source) {
  return WithJsonErrors(source, [&] {
    const JsonFields f(j, source);
    ContactModel m;
    m.dimensions = static_cast<int>(f.Integer("dimensions"));
    if (m.dimensions <= 0 || m.dimensions % 3) f.Fail("dimensions", "a positive multiple of 3");
    const int sensors = m.dimensions / 3;
    auto sensor = [&](const char* key) {
      const auto v = f.Integer(key);
      if (v < 0 || v >= sensors) f.Fail(key, "a sensor index below " + std::to_string(sensors));
      return static_cast<int>(v);
    };
    m.lips.upper = sensor("upper_sensor");
    m.lips.lower = sensor("lower_sensor");
    const auto axis = f.Integer("vertical_axis");
    if (axis < 0 || axis > 2) f.Fail("vertical_axis", "0, 1 or 2");
    m.lips.vertical_axis = static_cast<int>(axis);
    const auto set = PhoneSetFromName(f.String("phone_set"));
    if (!set) f.Fail("phone_set", "a phone set facemo knows");
    m.lips.phone_set = *set;
    const Eigen::VectorXd dir =
        VectorFromJson(f.Array("direction"), source, f.FieldName("direction"), 3);
    if (!(std::abs(dir.norm() - 1) < 1e-6)) f.Fail("direction", "a unit vector of 3 numbers");
    m.direction = dir;
    m.gap_mm = f.Number("gap_mm");
    m.closed_mm = f.Number("closed_mm");
    if (!std::isfinite(m.gap_mm) || !std::isfinite(m.closed_mm))
      f.Fail("gap_mm", "finite numbers (mm)");
    m.bilabials = static_cast<int>(f.Integer("bilabials"));
    m.source = f.String("source");
    if (m.source != "bilabials" && m.source != "rest")
      f.Fail("source", "\"bilabials\" or \"rest\"");
    m.options.reach_s = f.Number("reach_s");
    if (!(m.options.reach_s > 0 && m.options.reach_s <= 1)) f.Fail("reach_s", "a time in (0, 1] s");
    if (f.Has("shapes")) {  // written since the shape targets
      m.options.labiodental = m.options.rounding = false;
      for (const auto& s : f.Array("shapes")) {
        const JsonFields g(s, source + ": shapes");
        ShapeTarget t;
        t.phone = g.String("phone");
        t.kind = g.String("kind");
        if (t.kind != "labiodental" && t.kind != "rounding")
          g.Fail("kind", "\"labiodental\" or \"rounding\"");
        ShapeFunctionals(t.kind, m.lips.vertical_axis, &t.upper, &t.lower);
        auto rows = [&](const char* key, Eigen::MatrixX3d* out) {
          const auto& a = g.Array(key);
          if (static_cast<Eigen::Index>(a.size()) != out->rows())
            g.Fail(key, std::to_string(out->rows()) + " rows for a " + t.kind + " target");
          for (size_t i = 0; i < a.size(); ++i)
            out->row(static_cast<Eigen::Index>(i)) =
                VectorFromJson(a[i], source, g.FieldName(key), 3).transpose();
        };
        rows("upper", &t.upper);
        rows("lower", &t.lower);
        t.target = VectorFromJson(g.Array("target_mm"), source, g.FieldName("target_mm"),
                                  static_cast<size_t>(t.upper.rows()));
        if (!t.target.allFinite()) g.Fail("target_mm", "finite numbers (mm)");
        t.middles = static_cast<int>(g.Integer("middles"));
        (t.kind == "labiodental" ? m.options.labiodental : m.options.rounding) = true;
        m.shapes.push_back(std::move(t));
      }
    }
    return m;
  });
}

}  // namespace facemo::learn
