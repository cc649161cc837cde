#include "eval/same_words.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/phonesets.h"

namespace facemo::eval {
namespace {

// The boundary pairs (test time, train time) of the phones an edit-distance alignment matches
// (identical or substituted), sorted; empty when the distance exceeds `max_edits` of the test.
std::vector<std::pair<double, double>> Anchors(const std::vector<TimedLabel>& test,
                                               const std::vector<TimedLabel>& train,
                                               double max_edits) {
  const size_t n = test.size(), m = train.size();
  std::vector<std::vector<size_t>> d(n + 1, std::vector<size_t>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (size_t j = 0; j <= m; ++j) d[0][j] = j;
  auto sub = [&](size_t i, size_t j) -> size_t { return test[i].label == train[j].label ? 0 : 1; };
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j)
      d[i][j] = std::min({d[i - 1][j - 1] + sub(i - 1, j - 1), d[i - 1][j] + 1, d[i][j - 1] + 1});
  std::vector<std::pair<double, double>> anchors;
  if (n == 0 || static_cast<double>(d[n][m]) > max_edits * static_cast<double>(n)) return anchors;
  for (size_t i = n, j = m; i > 0 && j > 0;) {
    if (d[i][j] == d[i - 1][j - 1] + sub(i - 1, j - 1)) {
      anchors.emplace_back(test[i - 1].end_s, train[j - 1].end_s);
      anchors.emplace_back(test[i - 1].start_s, train[j - 1].start_s);
      --i, --j;
    } else if (d[i][j] == d[i - 1][j] + 1) {
      --i;
    } else {
      --j;
    }
  }
  std::sort(anchors.begin(), anchors.end());
  return anchors;
}

// Test time -> train time, piecewise linear between the anchors, clamped to the first and last.
double Warp(const std::vector<std::pair<double, double>>& a, double t) {
  if (t <= a.front().first) return a.front().second;
  if (t >= a.back().first) return a.back().second;
  const auto it = std::upper_bound(a.begin(), a.end(), std::make_pair(t, -1e300));
  const auto& [t1, s1] = *it;
  const auto& [t0, s0] = *(it - 1);
  return t1 > t0 ? s0 + (t - t0) / (t1 - t0) * (s1 - s0) : s1;
}

}  // namespace

std::vector<TimedLabel> SpokenPhones(const learn::LipTake& take) {
  std::vector<TimedLabel> out;
  for (const auto& p : take.phones) {
    if (IsPauseLabel(p.label)) continue;
    const std::string label = ToArpabet(PhoneSet::kArpabet, p.label).value_or(p.label);
    if (!take.valid[static_cast<size_t>(learn::NearestFrame(take, learn::PhoneMiddle(p)))])
      continue;
    out.push_back({p.start_s, p.end_s, label});
  }
  return out;
}

std::optional<Eigen::MatrixXd> SameWordsReference(const learn::LipTake& test,
                                                  const std::vector<learn::LipTake>& train,
                                                  double max_edits) {
  const std::vector<TimedLabel> spoken = SpokenPhones(test);
  const Eigen::Index d = test.frames.rows(), n = test.frames.cols();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(d, n);
  std::vector<int> count(static_cast<size_t>(n), 0);
  int matched = 0;
  for (const auto& take : train) {
    if (take.frames.rows() != d || take.frames.cols() < 2) continue;
    const auto anchors = Anchors(spoken, SpokenPhones(take), max_edits);
    if (anchors.empty()) continue;
    ++matched;
    for (Eigen::Index f = 0; f < n; ++f) {
      const double u = Warp(anchors, f / test.rate_hz) * take.rate_hz;
      const Eigen::Index k = std::clamp<Eigen::Index>(static_cast<Eigen::Index>(std::floor(u)), 0,
                                                      take.frames.cols() - 2);
      if (!take.valid[static_cast<size_t>(k)] || !take.valid[static_cast<size_t>(k + 1)]) continue;
      const double w = std::clamp(u - static_cast<double>(k), 0.0, 1.0);
      sum.col(f) += (1 - w) * take.frames.col(k) + w * take.frames.col(k + 1);
      ++count[static_cast<size_t>(f)];
    }
  }
  if (matched == 0) return std::nullopt;
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(d, n, std::nan(""));
  std::vector<bool> known(static_cast<size_t>(n), false);
  for (Eigen::Index f = 0; f < n; ++f) {
    if (count[static_cast<size_t>(f)] == 0) continue;
    out.col(f) = sum.col(f) / count[static_cast<size_t>(f)];
    known[static_cast<size_t>(f)] = true;
  }
  if (std::find(known.begin(), known.end(), true) == known.end()) return std::nullopt;
  learn::InterpolateMissingColumns(known, &out);
  return out;
}

}  // namespace facemo::eval
