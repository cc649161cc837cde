#include "preprocess/clean.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "core/error.h"
#include "core/options.h"
#include "preprocess/normalize.h"

namespace facemo::preprocess {
namespace {

using Positions = std::vector<Eigen::Vector3d>;  // one marker's fill, frame by frame over a gap

bool Has(const MarkerTrajectories& m, int64_t f, int k) {
  return SampleHasPosition(m.flags[m.sample_index(f, k)]);
}

struct Gap {
  int marker;
  int64_t first, frames;  // frames first .. first + frames - 1 are missing
  bool spike = false;
};

std::vector<Gap> FindGaps(const MarkerTrajectories& m) {
  std::vector<Gap> gaps;
  for (int k = 0; k < m.marker_count(); ++k) {
    for (int64_t f = 0; f < m.frame_count;) {
      if (Has(m, f, k)) {
        ++f;
        continue;
      }
      int64_t g = f;
      while (g < m.frame_count && !Has(m, g, k)) ++g;
      gaps.push_back({k, f, g - f});
      f = g;
    }
  }
  return gaps;
}

// Cubic Hermite across the gap: the endpoint values and velocities come from lines fitted to up to
// three known frames on each side (less noise than a single difference). One-sided gaps at the
// ends of the take are not extrapolated.
std::optional<Positions> SplineFill(const MarkerTrajectories& m, const Gap& g) {
  const int64_t a = g.first - 1, b = g.first + g.frames;
  if (a < 0 || b >= m.frame_count) return std::nullopt;
  auto side = [&](int64_t edge, int dir, Eigen::Vector3d& p, Eigen::Vector3d& v) {
    std::vector<int64_t> fs;
    for (int64_t f = edge; fs.size() < 3 && f >= 0 && f < m.frame_count && std::llabs(f - edge) < 6;
         f += dir) {
      if (Has(m, f, g.marker))
        fs.push_back(f);
      else
        break;
    }
    if (fs.empty()) return false;
    if (fs.size() == 1) {
      p = m.position(edge, g.marker).cast<double>();
      v.setZero();
      return true;
    }
    double st = 0, stt = 0;
    Eigen::Vector3d sp = Eigen::Vector3d::Zero(), stp = Eigen::Vector3d::Zero();
    for (int64_t f : fs) {
      const double t = static_cast<double>(f - edge);
      const Eigen::Vector3d x = m.position(f, g.marker).cast<double>();
      st += t, stt += t * t, sp += x, stp += t * x;
    }
    const double n = static_cast<double>(fs.size()), den = n * stt - st * st;
    v = (n * stp - st * sp) / den;
    p = (sp - v * st) / n;
    return true;
  };
  Eigen::Vector3d pa, va, pb, vb;
  if (!side(a, -1, pa, va) || !side(b, +1, pb, vb)) return std::nullopt;
  const double span = static_cast<double>(b - a);
  Positions out;
  for (int64_t f = g.first; f < b; ++f) {
    const double s = static_cast<double>(f - a) / span;
    const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
    const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
    out.push_back(h00 * pa + h10 * span * va + h01 * pb + h11 * span * vb);
  }
  return out;
}

// Rigid-body fill: the marker rides with the other rigid markers. From the nearest frame on each
// side where the marker and at least three others are seen, carry its position by the rigid
// motion of the others, and blend the two estimates across the gap.
std::optional<Positions> RigidFill(const MarkerTrajectories& m, const Gap& g,
                                   const std::vector<int>& rigid) {
  if (std::find(rigid.begin(), rigid.end(), g.marker) == rigid.end()) return std::nullopt;
  auto reference = [&](int64_t from, int dir) -> int64_t {
    for (int64_t f = from; f >= 0 && f < m.frame_count; f += dir) {
      if (!Has(m, f, g.marker)) continue;
      int n = 0;
      for (int r : rigid) n += r != g.marker && Has(m, f, r);
      if (n >= 3) return f;
    }
    return -1;
  };
  const int64_t before = reference(g.first - 1, -1), after = reference(g.first + g.frames, +1);
  if (before < 0 && after < 0) return std::nullopt;
  auto carry = [&](int64_t ref, int64_t f) -> std::optional<Eigen::Vector3d> {
    std::vector<int> common;
    for (int r : rigid) {
      if (r != g.marker && Has(m, ref, r) && Has(m, f, r)) common.push_back(r);
    }
    if (common.size() < 3) return std::nullopt;
    Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(common.size())),
        b(3, static_cast<Eigen::Index>(common.size()));
    for (size_t i = 0; i < common.size(); ++i) {
      a.col(static_cast<Eigen::Index>(i)) = m.position(ref, common[i]).cast<double>();
      b.col(static_cast<Eigen::Index>(i)) = m.position(f, common[i]).cast<double>();
    }
    return FitRigid(a, b) * m.position(ref, g.marker).cast<double>();
  };
  Positions out;
  for (int64_t f = g.first; f < g.first + g.frames; ++f) {
    const std::optional<Eigen::Vector3d> pb = before >= 0 ? carry(before, f) : std::nullopt;
    const std::optional<Eigen::Vector3d> pa = after >= 0 ? carry(after, f) : std::nullopt;
    if (!pb && !pa) return std::nullopt;
    if (pb && pa) {
      const double w = static_cast<double>(f - before) / static_cast<double>(after - before);
      out.push_back((1 - w) * *pb + w * *pa);
    } else {
      out.push_back(pb ? *pb : *pa);
    }
  }
  return out;
}

// Low-rank fill: the donors are the markers seen through the whole gap that move most like this
// one (correlation of displacements over frames where both are seen). On frames where the marker
// and all donors are seen, a rank-r PCA of [donors, marker] coordinates; in the gap, the
// components are found from the donors alone (least squares) and give the marker back. Donors
// and components are learnt from the frames within o.pca_window_s of the gap, so a gap costs the
// same in a long take as in a short one (and the face's recent motion speaks for it).
std::optional<Positions> PcaFill(const MarkerTrajectories& m, const Gap& g, const CleanOptions& o) {
  const int64_t reach = static_cast<int64_t>(
      std::ceil(std::min(o.pca_window_s * m.rate_hz, static_cast<double>(m.frame_count))));
  const int64_t lo = std::max<int64_t>(0, g.first - reach);
  const int64_t hi = std::min<int64_t>(m.frame_count, g.first + g.frames + reach);
  std::vector<int> candidates;
  for (int k = 0; k < m.marker_count(); ++k) {
    if (k == g.marker) continue;
    bool seen = true;
    for (int64_t f = g.first; f < g.first + g.frames && seen; ++f) seen = Has(m, f, k);
    if (seen) candidates.push_back(k);
  }
  if (candidates.size() < 3) return std::nullopt;
  // Rank donors by |correlation| of displacement from their means, over frames both are seen.
  std::vector<std::pair<double, int>> ranked;
  for (int k : candidates) {
    Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
    int n = 0;
    for (int64_t f = lo; f < hi; ++f) {
      if (Has(m, f, g.marker) && Has(m, f, k))
        ma += m.position(f, g.marker).cast<double>(), mb += m.position(f, k).cast<double>(), ++n;
    }
    if (n < 10) continue;
    ma /= n, mb /= n;
    double sab = 0, saa = 0, sbb = 0;
    for (int64_t f = lo; f < hi; ++f) {
      if (!(Has(m, f, g.marker) && Has(m, f, k))) continue;
      const Eigen::Vector3d da = m.position(f, g.marker).cast<double>() - ma,
                            db = m.position(f, k).cast<double>() - mb;
      sab += std::fabs(da.dot(db)), saa += da.squaredNorm(), sbb += db.squaredNorm();
    }
    ranked.emplace_back(sab / std::sqrt(saa * sbb + 1e-30), k);
  }
  std::sort(ranked.rbegin(), ranked.rend());
  // The most correlated donors, as many as leave enough frames where all of them and the marker
  // are seen (every donor's own gaps shrink the training set).
  std::vector<int> donors;
  std::vector<int64_t> train;
  for (int want = std::min<int>(o.pca_donors, static_cast<int>(ranked.size())); want >= 3; --want) {
    donors.clear();
    for (int i = 0; i < want; ++i) donors.push_back(ranked[static_cast<size_t>(i)].second);
    train.clear();
    for (int64_t f = lo; f < hi; ++f) {
      bool all = Has(m, f, g.marker);
      for (size_t i = 0; i < donors.size() && all; ++i) all = Has(m, f, donors[i]);
      if (all) train.push_back(f);
    }
    if (static_cast<int>(train.size()) >= std::max(2 * (3 * want + 3), 20)) break;
  }
  const int dims = static_cast<int>(3 * donors.size() + 3);
  const int rank = std::min<int>(o.pca_rank, static_cast<int>(3 * donors.size()) - 1);
  if (donors.size() < 3 || static_cast<int>(train.size()) < std::max(2 * dims, 20))
    return std::nullopt;
  auto row = [&](int64_t f) {
    Eigen::VectorXd x(dims);
    for (size_t d = 0; d < donors.size(); ++d)
      x.segment<3>(static_cast<Eigen::Index>(3 * d)) = m.position(f, donors[d]).cast<double>();
    x.tail<3>() = m.position(f, g.marker).cast<double>();
    return x;
  };
  // Principal axes as the eigenvectors of the covariance (dims x dims, accumulated frame by
  // frame about the mean: the same axes as an SVD of the centred frames, without holding them).
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(dims);
  for (int64_t f : train) mean += row(f);
  mean /= static_cast<double>(train.size());
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(dims, dims);
  for (int64_t f : train) {
    const Eigen::VectorXd c = row(f) - mean;
    cov.selfadjointView<Eigen::Lower>().rankUpdate(c);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(
      cov.selfadjointView<Eigen::Lower>().toDenseMatrix());
  const Eigen::MatrixXd v = eig.eigenvectors().rightCols(rank);  // the largest eigenvalues
  const Eigen::MatrixXd v_donor = v.topRows(dims - 3), v_marker = v.bottomRows(3);
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(v_donor);
  Positions out;
  for (int64_t f = g.first; f < g.first + g.frames; ++f) {
    const Eigen::VectorXd y = row(f).head(dims - 3);  // the marker's own slot is not used here
    const Eigen::VectorXd coeff = qr.solve(y - mean.head(dims - 3));
    out.push_back(mean.tail<3>() + v_marker * coeff);
  }
  return out;
}

std::optional<Positions> Fill(FillMethod method, const MarkerTrajectories& m, const Gap& g,
                              const std::vector<int>& rigid, const CleanOptions& o) {
  switch (method) {
    case FillMethod::kSpline:
      return SplineFill(m, g);
    case FillMethod::kRigid:
      return RigidFill(m, g, rigid);
    case FillMethod::kPca:
      return PcaFill(m, g, o);
    case FillMethod::kAuto:
      break;
  }
  return std::nullopt;
}

// Error of a method on known frames next to the gap, hidden as a gap of the same length (up to
// o.hidden_windows times on each side where the marker is seen). Infinity if it cannot fill them.
double HiddenError(FillMethod method, MarkerTrajectories& m, const Gap& g,
                   const std::vector<int>& rigid, const CleanOptions& o) {
  double sum = 0;
  int n = 0;
  std::vector<int64_t> starts;  // nearest first, alternating sides, 4 frames between windows
  for (int i = 1; i <= o.hidden_windows; ++i) {
    starts.push_back(g.first - i * (g.frames + 4));
    starts.push_back(g.first + i * (g.frames + 4));
  }
  for (int64_t start : starts) {
    const Gap test{g.marker, start, g.frames};
    if (start < 1 || start + g.frames >= m.frame_count) continue;
    bool known = true;
    for (int64_t f = start - 1; f <= start + g.frames && known; ++f) known = Has(m, f, g.marker);
    if (!known) continue;
    std::vector<uint8_t> saved;
    for (int64_t f = start; f < start + g.frames; ++f) {
      saved.push_back(m.flags[m.sample_index(f, g.marker)]);
      m.flags[m.sample_index(f, g.marker)] = kSampleOccluded;
    }
    const std::optional<Positions> fill = Fill(method, m, test, rigid, o);
    for (int64_t f = start; f < start + g.frames; ++f)
      m.flags[m.sample_index(f, g.marker)] = saved[static_cast<size_t>(f - start)];
    if (!fill) return INFINITY;
    for (int64_t f = start; f < start + g.frames; ++f) {
      sum += ((*fill)[static_cast<size_t>(f - start)] - m.position(f, g.marker).cast<double>())
                 .squaredNorm();
      ++n;
    }
  }
  return n > 0 ? std::sqrt(sum / n) : -1.0;  // -1: nothing could be tested
}

int64_t RemoveSpikes(MarkerTrajectories& m, const CleanOptions& o) {
  int64_t removed = 0;
  for (int k = 0; k < m.marker_count(); ++k) {
    std::vector<double> acc(static_cast<size_t>(m.frame_count), -1.0);
    std::vector<double> values;
    for (int64_t f = 1; f + 1 < m.frame_count; ++f) {
      if (!(Has(m, f - 1, k) && Has(m, f, k) && Has(m, f + 1, k))) continue;
      const double a = (m.position(f - 1, k) - 2 * m.position(f, k) + m.position(f + 1, k))
                           .cast<double>()
                           .norm();
      acc[static_cast<size_t>(f)] = a;
      values.push_back(a);
    }
    if (values.size() < 10) continue;
    std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2),
                     values.end());
    const double limit = std::max(o.spike_factor * values[values.size() / 2], o.spike_min_mm);
    // A spike of height s gives |second difference| 2s at its frame and s at each neighbour: take
    // the local maximum only.
    for (int64_t f = 1; f + 1 < m.frame_count; ++f) {
      const double a = acc[static_cast<size_t>(f)];
      if (a <= limit || a < acc[static_cast<size_t>(f - 1)] || a < acc[static_cast<size_t>(f + 1)])
        continue;
      const size_t s = m.sample_index(f, k);
      m.flags[s] |= kSampleOccluded | kSampleSpike;
      ++removed;
    }
  }
  return removed;
}

}  // namespace

const char* FillMethodName(FillMethod m) {
  switch (m) {
    case FillMethod::kAuto:
      return "auto";
    case FillMethod::kSpline:
      return "spline";
    case FillMethod::kRigid:
      return "rigid";
    case FillMethod::kPca:
      return "pca";
  }
  return "?";
}

void CleanOptions::Check() const {
  CheckOption(max_gap_frames >= 1, "max_gap_frames", max_gap_frames, ">= 1");
  CheckOption(spike_factor > 1, "spike_factor", spike_factor, "> 1");
  CheckOption(pca_rank >= 1, "pca_rank", pca_rank, ">= 1");
  CheckOption(pca_window_s > 0 && pca_window_s <= 1e6, "pca_window_s", pca_window_s,
              "0 < s <= 1e6");
  CheckRange("hidden_windows", hidden_windows, 1, 64);
  CheckOption(pca_donors >= 3, "pca_donors", pca_donors, ">= 3");
}

CleanReport Clean(MarkerTrajectories& m, const CleanOptions& o, Progress& progress) {
  o.Check();
  m.Validate("clean");
  CleanReport report;
  if (o.remove_spikes) report.spikes_removed = RemoveSpikes(m, o);
  std::vector<int> rigid;
  for (const auto& l : o.rigid_markers) {
    const int k = m.FindMarker(l);
    if (k >= 0) rigid.push_back(k);
  }
  const std::vector<Gap> gaps = FindGaps(m);
  // Fills are computed on the data as recorded and applied at the end, so that no fill feeds
  // another.
  struct Pending {
    Gap gap;
    Positions fill;
    FillMethod method;
  };
  std::vector<Pending> pending;
  progress.Begin("clean", static_cast<int64_t>(gaps.size()));
  for (const Gap& g : gaps) {
    GapReport r;
    r.marker = m.labels[static_cast<size_t>(g.marker)];
    r.first_frame_index = g.first;
    r.frames = g.frames;
    r.spike = (m.flags[m.sample_index(g.first, g.marker)] & kSampleSpike) != 0;
    r.method = "none";
    progress.Advance();
    if (g.frames > o.max_gap_frames) {
      report.gaps.push_back(r);
      ++report.gaps_left;
      continue;
    }
    FillMethod chosen = o.method;
    if (o.method == FillMethod::kAuto) {
      // The method with the smallest error on the hidden frames (ties: the earlier in the
      // list). Four hidden windows a side, not two: with two, the choice between close methods
      // was the noise of a few frames and auto lost to the low-rank fill alone; with four it
      // beats every single method (docs/clean.md). With nothing around the gap to hide (a long
      // gap near the take's end, or among other gaps) the low-rank fill is taken untested: it
      // is the best single method on the performer, and the fallbacks below cover it where it
      // cannot run.
      double best = INFINITY;
      chosen = FillMethod::kPca;
      bool tested = false;
      for (FillMethod candidate : {FillMethod::kPca, FillMethod::kRigid, FillMethod::kSpline}) {
        const double e = HiddenError(candidate, m, g, rigid, o);
        if (e < 0 || !std::isfinite(e)) continue;  // untestable or inapplicable here
        r.hidden_rms_mm[FillMethodName(candidate)] = e;
        if (e < best) best = e, chosen = candidate;
        tested = true;
      }
      r.estimated_rms_mm = tested && std::isfinite(best) ? best : 0.0;
    }
    std::optional<Positions> fill = Fill(chosen, m, g, rigid, o);
    if (!fill && o.method == FillMethod::kAuto) {
      for (FillMethod fallback : {FillMethod::kRigid, FillMethod::kPca, FillMethod::kSpline}) {
        if ((fill = Fill(fallback, m, g, rigid, o))) {
          chosen = fallback;
          break;
        }
      }
    }
    if (!fill) {
      report.gaps.push_back(r);
      ++report.gaps_left;
      continue;
    }
    r.method = FillMethodName(chosen);
    report.gaps.push_back(r);
    pending.push_back({g, std::move(*fill), chosen});
  }
  progress.End();
  for (const Pending& p : pending) {
    for (int64_t f = p.gap.first; f < p.gap.first + p.gap.frames; ++f) {
      const size_t s = m.sample_index(f, p.gap.marker);
      m.set_position(f, p.gap.marker, p.fill[static_cast<size_t>(f - p.gap.first)].cast<float>());
      // Provenance: still "not measured" (occluded), now with how it was filled.
      m.flags[s] |=
          kSampleOccluded | (p.method == FillMethod::kSpline ? kSampleInterpolated : kSampleFilled);
      m.residuals_mm[s] = 0.0f;
      ++report.samples_filled;
    }
  }
  return report;
}

}  // namespace facemo::preprocess
