// The speaker's lip contacts (docs/learn.md, "Lip contacts"): what the lips do at the phones a
// viewer judges first (JALI, Edwards et al. 2016). At P, B and M the lips meet. Markers sit on
// the vermilion, so "closed" is not a gap of 0 but the speaker's own: the gap between the upper-
// and lower-lip markers along their mean direction at the training takes' bilabial middles, its
// median the target and its 95th percentile of |UL - LL| the widest a closure may be. Synthesis
// meets the target at every bilabial middle as an equality inside the generation (the trajectory
// and fusion models' maximum-likelihood solve; learn/trajectory.h) or, for the window model and
// the paper's, through a smooth correction that reaches the pinned frames exactly and fades over
// `ContactOptions::reach_s` on either side (ApplyContacts: the least squared correction and
// squared acceleration of it; a clamp would break the velocity). A speaker whose training takes
// show no bilabial gets the lips' gap in their rest shape (the pauses' middles, else every frame)
// and a warning.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/labels.h"
#include "core/phonesets.h"
#include "learn/lip_take.h"

namespace facemo::learn {

// Where the lips are in a model's coordinates (3 x sensors): the sensor indices of the upper- and
// lower-lip markers (-1: absent), the head frame's vertical axis, and how the phones are spelt.
struct LipLandmarks {
  int upper = -1, lower = -1;
  int vertical_axis = 2;
  PhoneSet phone_set = PhoneSet::kArpabet;
  // UL and LL by name among `sensors`.
  static LipLandmarks Of(const std::vector<std::string>& sensors, int vertical_axis,
                         PhoneSet phone_set);
  bool Complete() const { return upper >= 0 && lower >= 0; }
};

// A pinned frame: the functionals' values (rows of `functionals` . x, mm) must equal `target`.
struct ContactPin {
  Eigen::Index frame = 0;
  Eigen::MatrixXd functionals;  // k x dims
  Eigen::VectorXd target;       // k, mm
};

struct ContactOptions {
  // How far a correction made by ApplyContacts reaches on either side of a pinned frame (s): the
  // time constant of its decay (about half a phone; larger values move more of the neighbours).
  double reach_s = 0.04;
  // The lips' shapes learned and met beside the closure (ShapeTarget): the lower lip on the
  // upper teeth at F and V, the lips' protrusion at UW, W and OW. Off by default: measured on the
  // performer they pull the learned models' lips at those phones further from the recording
  // (docs/learn.md, "Lip contacts"): unlike the closure, these shapes depend on their context.
  bool labiodental = false, rounding = false;
  void Check() const;  // throws facemo::Error naming the option
};

// A lip shape a phone must show, beyond the closure, learned as the closure is (the median of
// the functionals' values at the phone's middles in the training takes, at least 3): at F and V
// the lower lip's position in the head frame (the upper teeth are fixed there: the lip on the
// teeth), at UW, W and OW the lips' centre off the vertical (their protrusion). Each functional
// is upper . UL + lower . LL (one row each, mm).
struct ShapeTarget {
  std::string phone;  // ARPAbet
  std::string kind;   // "labiodental" or "rounding"
  Eigen::MatrixX3d upper, lower;
  Eigen::VectorXd target;
  int middles = 0;
};

struct ContactModel {
  LipLandmarks lips;
  int dimensions = 0;                  // 3 x sensors
  Eigen::Vector3d direction{0, 0, 1};  // unit mean of UL - LL at the bilabial middles
  double gap_mm = 0;                   // median of direction . (UL - LL) there: the target
  double closed_mm = 0;                // 95th percentile of |UL - LL| there: a closure's widest
  int bilabials = 0;                   // training middles it was learned from (0: the rest shape)
  std::string source;                  // "bilabials" or "rest" (no bilabial in the training takes)
  std::vector<ShapeTarget> shapes;     // F V UW W OW, those the takes had enough of
  ContactOptions options;

  // The pins of `phones` at frame `times` (one per middle of a bilabial or of a phone with a
  // ShapeTarget inside the times).
  std::vector<ContactPin> Pins(const std::vector<TimedLabel>& phones,
                               const std::vector<double>& times) const;
  // One line for logs and reports: the closure and what it was learned from.
  std::string Describe() const;
  // The lips' aperture |UL - LL| of a frame (mm).
  double Aperture(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // The same contacts on other coordinates: `sensors` (3 x sensors.size()), UL and LL found by
  // name; nullopt when they are not among them.
  std::optional<ContactModel> OnSensors(const std::vector<std::string>& sensors) const;
  // The bilabial middles of `phones` inside `times` and how many of them `y` closes (aperture
  // no wider than closed_mm).
  std::pair<int, int> Closed(const std::vector<TimedLabel>& phones,
                             const std::vector<double>& times, const Eigen::MatrixXd& y) const;

  nlohmann::json ToJson() const;
  static ContactModel FromJson(const nlohmann::json& j, const std::string& source);
};

// Learned from the training takes; throws facemo::Error when `lips` lacks UL or LL or the takes
// have no valid frame. `warning` receives the fallback's sentence when there is no bilabial.
ContactModel LearnContactModel(const std::vector<LipTake>& takes, const LipLandmarks& lips,
                               const ContactOptions& options = {}, std::string* warning = nullptr);

// The shape targets (ContactModel::shapes) of the takes, as options ask: called by
// LearnContactModel, with `m` learned up to them.
void LearnShapeTargets(const std::vector<LipTake>& takes, ContactModel* m);

// The index of `name` among `sensors`, -1 when absent.
int SensorIndex(const std::vector<std::string>& sensors, const std::string& name);

// Whether a phone (in the landmarks' phone set) is P, B or M.
bool IsBilabial(const std::string& label, PhoneSet set);

// `y` (dims x times.size(), at rate_hz) changed by the least correction, smooth over reach_s,
// that meets every pin exactly (for trajectories a model generated without them).
void ApplyContacts(const std::vector<ContactPin>& pins, double rate_hz, double reach_s,
                   Eigen::MatrixXd* y);
// The rate of uniform frame times (1 for fewer than two).
double RateOf(const std::vector<double>& times);

// A model's trajectories for `phones` at `times` with `pins` met: inside the generation of a
// model that takes pins (trajectory, fusion), by ApplyContacts for the others (window).
template <class Model>
Eigen::MatrixXd SynthesizePinned(const Model& model, const std::vector<TimedLabel>& phones,
                                 const std::vector<double>& times,
                                 const std::vector<ContactPin>& pins, double reach_s) {
  if constexpr (requires { model.Synthesize(phones, times, &pins); }) {
    return model.Synthesize(phones, times, &pins);
  } else {
    Eigen::MatrixXd y = model.Synthesize(phones, times);
    ApplyContacts(pins, RateOf(times), reach_s, &y);
    return y;
  }
}

// SynthesizeContext (learn/lip_take.h) with the speaker's lip contacts met when `contacts` is
// given (their pins placed by every phone, the unseen pause's frames interpolated after).
template <class Model>
Eigen::MatrixXd SynthesizeContext(const Model& model, const std::vector<TimedLabel>& phones,
                                  const KeyShapes& keys, const std::vector<double>& times,
                                  const ContactModel* contacts) {
  if (contacts == nullptr) return SynthesizeContext(model, phones, keys, times);
  const std::vector<TimedLabel> known = ContextPhones(phones, keys);
  Eigen::MatrixXd y = SynthesizePinned(model, known, times, contacts->Pins(phones, times),
                                       contacts->options.reach_s);
  if (known.size() != phones.size()) InterpolateUncovered(known, times, &y);
  return y;
}

}  // namespace facemo::learn
