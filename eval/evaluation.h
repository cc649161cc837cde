// Evaluation against recorded motion (paper Sec. VII): a test take's trajectories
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

#include "core/phonesets.h"
#include "learn/coart_select.h"
#include "learn/coarticulation.h"
#include "learn/contact.h"
#include "learn/trajectory.h"
#include "learn/window.h"

namespace facemo::eval {

// Key shapes, slices and masks of takes: learn/lip_take.h.
using learn::KeyShapes;
using learn::Mask;
using learn::PhoneMiddleKeyShapes;
using learn::Slice;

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
// targets and ignores the key shapes; kWindow: the sliding-window regression (learn/window.h),
// which does too; kFusion: the two as a product of experts (learn/fusion.h); the rest are the
// baselines.
enum class Method { kDeng2006, kTrajectory, kWindow, kFusion, kLinear, kCosine, kDominance };
// A test phone whose label no training phone had: left out of the key sequence (the methods
// interpolate across it), or given the mean of the key shapes, or the pause's ("sp"/"sil").
enum class UnseenPolicy { kSkip, kMeanKey, kPauseKey };
const char* MethodName(Method m);
// The name under which SettingResult keeps the same-words reference (eval/same_words.h).
inline constexpr char kSameWords[] = "same_words";

// Trajectories (rows of the take's frames) of `take`'s phones at its frame times.
// The trained models a method may need (those it does not need may be null).
struct TrainedModels {
  const learn::CoarticulationModel* deng2006 = nullptr;
  const learn::TrajectoryModel* trajectory = nullptr;
  const DominanceModel* dominance = nullptr;
  const learn::WindowModel* window = nullptr;
  const learn::FusionModel* fusion = nullptr;
  // The speaker's lip contacts (learn/contact.h), met by the paper's and the learned models when
  // given; the baselines never see them.
  const learn::ContactModel* contacts = nullptr;
};
Eigen::MatrixXd SynthesizeTake(Method method, const learn::LipTake& take, const KeyShapes& keys,
                               const TrainedModels& models, learn::SynthesisStats* stats = nullptr,
                               UnseenPolicy unseen = UnseenPolicy::kSkip);

// Where the lips are in a setting's sensors and coordinates, and how its phones are spelt: for
// the errors by phone class (sensor indices -1 where the setting lacks the sensor).
struct LipFrame {
  int upper = -1, lower = -1, left_corner = -1, right_corner = -1;  // UL, LL, LCL, LCR
  int vertical_axis = 2, forward_axis = 1;
  PhoneSet phone_set = PhoneSet::kArpabet;
  // The widest |UL - LL| a closure may have (the train takes' ContactModel::closed_mm; NaN: no
  // closure counts).
  double closed_mm = std::nan("");
  static LipFrame Of(const std::vector<std::string>& sensors, int vertical_axis, int forward_axis,
                     PhoneSet phone_set);
};

// Errors of one articulatory measure at the middles of one class of phones (recorded - synthesised
// compared frame by frame at the frame nearest each middle):
//   "bilabial_aperture"   P B M: lip aperture |UL - LL| (the lips should close)
//   "rounded_protrusion"  UW W: the lips' mean forward coordinate (they should protrude)
//   "open_aperture"       AA AE AH AO AW AY: lip aperture (the mouth should open)
//   "spread_width"        IY: mouth width |LCL - LCR| (the lips should spread)
//   "labiodental_lift"    F V: the lower lip's height (it should rise onto the upper teeth)
struct ClassError {
  double abs_sum = 0, signed_sum = 0, recorded_sum = 0;  // |s - r|, s - r, r; mm
  int count = 0;
  // P B M only: middles whose aperture is no wider than LipFrame::closed_mm, synthesised and
  // recorded (of `judged`, the middles with a threshold).
  int closed = 0, recorded_closed = 0, judged = 0;
  double ClosedShare() const {
    return judged ? static_cast<double>(closed) / judged : std::nan("");
  }
  double RecordedClosedShare() const {
    return judged ? static_cast<double>(recorded_closed) / judged : std::nan("");
  }
  double MeanAbs() const { return count ? abs_sum / count : std::nan(""); }
  double Bias() const { return count ? signed_sum / count : std::nan(""); }
  double MeanRecorded() const { return count ? recorded_sum / count : std::nan(""); }
  void Add(const ClassError& o) {
    abs_sum += o.abs_sum, signed_sum += o.signed_sum, recorded_sum += o.recorded_sum;
    count += o.count, closed += o.closed, recorded_closed += o.recorded_closed, judged += o.judged;
  }
};
const std::vector<std::string>& PhoneClassNames();

struct Score {
  double rmse_mm = 0;             // sqrt(mean over frames and sensors of the squared distance)
  double velocity_rmse_mm_s = 0;  // the same of the frame-to-frame velocities
  double correlation = 0;         // Pearson over every coordinate of every scored frame
  std::vector<double> sensor_rmse_mm;
  std::vector<std::pair<std::string, double>> worst_phones;  // phone label, RMSE in its span
  std::map<std::string, ClassError> classes;                 // by PhoneClassNames()
  int frames = 0;
};
// Frames from the first to the last phone middle that are valid in the recording; the class
// errors when `lips` is given.
Score ScoreTake(const learn::LipTake& truth, const Eigen::MatrixXd& synthesized,
                const LipFrame* lips = nullptr);
// Scores of several takes as one (frame-weighted; worst phones the five worst of all).
Score PoolScores(const std::vector<Score>& scores);

// Predicted durations (text only): each phone's mean duration in the train takes, backing off to
// the mean of its ARPAbet class and then of every phone.
struct DurationModel {
  std::map<std::string, double> phone_s, class_s;
  double all_s = 0.1;
  double Predict(const std::string& label, PhoneSet set) const;
};
DurationModel LearnDurations(const std::vector<learn::LipTake>& train, PhoneSet set);
// The take with its phones retimed by `model` (from its first phone's start), its frames as many
// as the new timing needs (all valid, not a recording).
learn::LipTake RetimeTake(const learn::LipTake& take, const DurationModel& model, PhoneSet set);
// A synthesis on `retimed`'s frames stretched uniformly onto `truth`'s frames, the retimed span
// from the first to the last phone middle onto the recorded one (linear interpolation in time).
Eigen::MatrixXd StretchOnto(const learn::LipTake& truth, const learn::LipTake& retimed,
                            const Eigen::MatrixXd& synthesized);

struct SettingResult {
  std::string name, description;
  std::vector<std::string> sensors;
  LipFrame lips;
  std::map<std::string, Score> scores;  // by method name; "learned" = the selected model's
  // The same with the phone durations predicted from the text (DurationModel), not the test's.
  std::map<std::string, Score> predicted;
  // The learned model chosen by cross-validation on the train takes only (never the test):
  // its method name (the most frequent choice when the setting has several folds, each fold's
  // in learned_per_fold), and each candidate's held-out position RMSE (mm; RMS over folds).
  std::string learned;
  std::vector<std::string> learned_per_fold;
  std::map<std::string, learn::CandidateScore> selection;
  std::string selection_folds;  // how the train takes were split
  std::string folds;            // how the setting's takes were split into train and test
  // Per method, per test unit (take): squared position error summed over frames and sensors
  // averaged (rmse^2 * frames), and frames; for the paired intervals.
  std::map<std::string, std::vector<std::pair<double, double>>> units;
  std::map<std::string, std::vector<std::pair<double, double>>> predicted_units;
  std::vector<std::string> unit_names;  // the test takes, in the order of units
  learn::SynthesisStats learned_stats;  // triphone / diphone / cosine joins of the learned model
  DominanceModel dominance;
  std::vector<std::string> notes;
  // For the plots: the test take and each method's trajectories (of the last test take).
  learn::LipTake test;
  std::map<std::string, Eigen::MatrixXd> curves;
};

// RMSE(a) / RMSE(b) over paired test units (rmse^2 * frames, frames each) with a percentile
// bootstrap 95 % interval over the units (`resamples` draws with replacement, fixed seed).
struct RatioInterval {
  double ratio = std::nan(""), low = std::nan(""), high = std::nan("");
  int units = 0;
};
RatioInterval BootstrapRmseRatio(const std::vector<std::pair<double, double>>& a,
                                 const std::vector<std::pair<double, double>>& b,
                                 int resamples = 2000, uint64_t seed = 1);

// A setting: its takes split into folds, each learned on its train takes and scored on its test
// takes, the scores pooled over every test take of every fold.
struct Fold {
  std::vector<learn::LipTake> train, test;
};
struct Setting {
  std::string name, description, folds_description;
  std::vector<std::string> sensors;
  std::vector<Fold> folds;
  int min_diphone = 2, min_triphone = 3;  // deng2006's instances per diphone / triphone model
  LipFrame lips;
  UnseenPolicy unseen = UnseenPolicy::kSkip;
  bool contacts = true;  // the paper's and the learned models meet the train takes' lip contacts
  learn::ContactOptions contact_options;  // which of them (the closure always)
};
// The folds run in parallel (up to `threads`, 0 = the machine's cores); deterministic.
SettingResult EvaluateSetting(const Setting& setting, const learn::CoartOptions& options,
                              int threads = 0);

// One fold: learns on `train`, scores on each of `test`.
SettingResult Evaluate(const std::string& name, const std::vector<learn::LipTake>& train,
                       const std::vector<learn::LipTake>& test, const learn::CoartOptions& options,
                       int min_diphone_segments, int min_triphone_segments,
                       UnseenPolicy unseen = UnseenPolicy::kSkip);

}  // namespace facemo::eval
