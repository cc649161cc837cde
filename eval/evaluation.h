// Evaluation against recorded motion (paper Sec. VII; issue #10): a test take's trajectories
// synthesised from its phones and times by the learned co-articulation model and by three
// baselines on the same key shapes (the mean of the train takes' phone-middle frames per phone
// label) and the same timing: linear and cosine interpolation between phone middles, and the
// Cohen-Massaro dominance model with its parameters fitted to the train takes by grid search.
// Scored from the first to the last phone middle of the test take.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "learn/coarticulation.h"
#include "learn/trajectory.h"

namespace facemo::eval {

// Key shapes: per phone label, the mean of the frames nearest the middles of its phones.
using KeyShapes = std::map<std::string, Eigen::VectorXd>;
KeyShapes PhoneMiddleKeyShapes(const std::vector<learn::LipTake>& takes);

// The part of a take from t0 to t1 (s), its phones those whose middle falls inside, times kept.
learn::LipTake Slice(const learn::LipTake& take, double t0, double t1);

// Cohen & Massaro (1993): each phone's target weighted by a dominance
// D(t) = alpha_phone * exp(-theta |t - middle|^c), the trajectory the dominance-weighted mean of
// the targets. theta and c are shared, alpha per phone label (1 when never fitted).
struct DominanceModel {
  double theta = 10.0;  // 1/s^c
  double c = 1.0;
  std::map<std::string, double> alpha;
};
// Grid search of theta and c, then alternating per-phone alpha (x0.5..x2 steps), minimising the
// position RMSE over the train takes' own spans.
DominanceModel FitDominance(const std::vector<learn::LipTake>& train, const KeyShapes& keys);

// kDeng2006: the paper's diphone/triphone weight curves over the key shapes (Algorithm 1);
// kTrajectory: the context-dependent trajectory model (learn/trajectory.h), which learns its own
// targets and ignores the key shapes; the rest are the baselines.
enum class Method { kDeng2006, kTrajectory, kLinear, kCosine, kDominance };
// A test phone whose label no training phone had: left out of the key sequence (the methods
// interpolate across it), or given the mean of the key shapes, or the pause's ("sp"/"sil").
enum class UnseenPolicy { kSkip, kMeanKey, kPauseKey };
const char* MethodName(Method m);

// Trajectories (rows of the take's frames) of `take`'s phones at its frame times.
// The trained models a method may need (those it does not need may be null).
struct TrainedModels {
  const learn::CoarticulationModel* deng2006 = nullptr;
  const learn::TrajectoryModel* trajectory = nullptr;
  const DominanceModel* dominance = nullptr;
};
Eigen::MatrixXd SynthesizeTake(Method method, const learn::LipTake& take, const KeyShapes& keys,
                               const TrainedModels& models, learn::SynthesisStats* stats = nullptr,
                               UnseenPolicy unseen = UnseenPolicy::kSkip);

struct Score {
  double rmse_mm = 0;             // sqrt(mean over frames and sensors of the squared distance)
  double velocity_rmse_mm_s = 0;  // the same of the frame-to-frame velocities
  double correlation = 0;         // Pearson over every coordinate of every scored frame
  std::vector<double> sensor_rmse_mm;
  std::vector<std::pair<std::string, double>> worst_phones;  // phone label, RMSE in its span
  int frames = 0;
};
// Frames from the first to the last phone middle that are valid in the recording.
Score ScoreTake(const learn::LipTake& truth, const Eigen::MatrixXd& synthesized);

struct SettingResult {
  std::string name, description;
  std::vector<std::string> sensors;
  std::map<std::string, Score> scores;  // by method name; "learned" = the selected model's
  // The learned model chosen by cross-validation on the train takes only (never the test):
  // its method name, and each candidate's pooled held-out position RMSE (mm).
  std::string learned;
  std::map<std::string, double> selection_rmse_mm;
  std::string selection_folds;  // how the train takes were split
  // Per method, per test unit (take): squared position error summed over frames and sensors
  // averaged (rmse^2 * frames), and frames; for the paired intervals.
  std::map<std::string, std::vector<std::pair<double, double>>> units;
  learn::SynthesisStats learned_stats;  // triphone / diphone / cosine joins of the learned model
  DominanceModel dominance;
  std::vector<std::string> notes;
  // For the plots: the test take and each method's trajectories (of the last test take).
  learn::LipTake test;
  std::map<std::string, Eigen::MatrixXd> curves;
};

// The learned model of a setting: deng2006 or the trajectory model (with its shrinkage, one of
// kTrajectoryShrinkages when there are 5 or more train takes, else the default), whichever has the
// lowest position RMSE when cross-validated over the train takes (k folds by take, up to 5; a
// single take: up to 5 contiguous stretches of its phones, each held out in turn). Fills r's
// learned, selection_rmse_mm ("deng2006", "trajectory(shrinkage S)") and selection_folds;
// `trajectory` receives the options of the best trajectory variant.
inline constexpr double kTrajectoryShrinkages[] = {0.25, 1.0, 4.0};
Method SelectLearnedModel(const std::vector<learn::LipTake>& train,
                          const learn::CoartOptions& options, int min_diphone, int min_triphone,
                          SettingResult* r, learn::TrajectoryOptions* trajectory);

// RMSE(a) / RMSE(b) over paired test units (rmse^2 * frames, frames each) with a percentile
// bootstrap 95 % interval over the units (`resamples` draws with replacement, fixed seed).
struct RatioInterval {
  double ratio = std::nan(""), low = std::nan(""), high = std::nan("");
  int units = 0;
};
RatioInterval BootstrapRmseRatio(const std::vector<std::pair<double, double>>& a,
                                 const std::vector<std::pair<double, double>>& b,
                                 int resamples = 2000, uint64_t seed = 1);

// Learns on `train`, scores on each of `test` (scores pooled over the test takes).
SettingResult Evaluate(const std::string& name, const std::vector<learn::LipTake>& train,
                       const std::vector<learn::LipTake>& test, const learn::CoartOptions& options,
                       int min_diphone_segments, int min_triphone_segments,
                       UnseenPolicy unseen = UnseenPolicy::kSkip);

}  // namespace facemo::eval
