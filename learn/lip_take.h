// The lip (or articulator) markers of one take with its phones: what the co-articulation models
// learn from and are scored against. Read from preprocessed take folders (facemo-align's phones) or
// made from imported EMA recordings.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/labels.h"
#include "core/take.h"

namespace facemo::learn {

// The lip markers of one take, with its phones.
struct LipTake {
  std::string name;
  std::string sentence;
  std::string expression;
  double rate_hz = 0.0;
  Eigen::MatrixXd frames;          // (3 x markers) x frames, mm, head frame
  std::vector<bool> valid;         // every lip marker has a position in that frame
  std::vector<TimedLabel> phones;  // ARPAbet and "sil", in take time (frame k at k / rate_hz)
};

// The paper's ten lip-area markers in the performer's layout (docs/performer.md).
std::vector<std::string> DefaultLipMarkers();

// Reads a preprocessed take folder: take.c3d and its "phones" attachment (facemo-align's
// phones.lab). Throws facemo::Error naming the take and what is missing.
LipTake ReadLipTake(const std::filesystem::path& take, const std::vector<std::string>& markers);
// The same from a take already read from `folder` (its phones file is read from there).
LipTake LipTakeFromTake(const Take& take, const std::filesystem::path& folder,
                        const std::vector<std::string>& markers);

// The middle time of a phone (s); the frame nearest `time_s` (clamped to the take); the take's
// frame times (frame k at k / rate_hz).
double PhoneMiddle(const TimedLabel& phone);
int64_t NearestFrame(const LipTake& take, double time_s);
std::vector<double> FrameTimes(const LipTake& take);

// Key shapes: per phone label, the mean of the frames nearest the middles of its phones.
using KeyShapes = std::map<std::string, Eigen::VectorXd>;
KeyShapes PhoneMiddleKeyShapes(const std::vector<LipTake>& takes);

// The part of a take from t0 to t1 (s), its phones those whose middle falls inside, times kept.
LipTake Slice(const LipTake& take, double t0, double t1);

// The take with only its frames from t0 to t1 (s) valid, every phone kept: the recording of that
// span as the training or test motion, its neighbours' phones still there as context (the text is
// input, not motion), so that nothing pretends a pause at the cut.
LipTake Mask(const LipTake& take, double t0, double t1);

// The phones a context model (trajectory, window, fusion) is given for `phones` when its train
// takes showed the labels of `keys`: all of them but a pause they never showed, which has no
// viseme class to back off to (any other unseen phone backs off through its class).
std::vector<TimedLabel> ContextPhones(const std::vector<TimedLabel>& phones, const KeyShapes& keys);
// The columns of `y` not `known`, interpolated linearly between the known columns on either
// side (held at the ends; left as they are when none is known).
void InterpolateMissingColumns(const std::vector<bool>& known, Eigen::MatrixXd* y);
// The frames of `y` (one column per time of `times`) that no phone of `phones` covers,
// interpolated linearly between the covered frames on either side (held at the ends).
void InterpolateUncovered(const std::vector<TimedLabel>& phones, const std::vector<double>& times,
                          Eigen::MatrixXd* y);
// A context model's trajectories for `phones` at `times`, an unseen pause left out
// (ContextPhones) and its frames interpolated across (InterpolateUncovered).
template <class Model>
Eigen::MatrixXd SynthesizeContext(const Model& model, const std::vector<TimedLabel>& phones,
                                  const KeyShapes& keys, const std::vector<double>& times) {
  const std::vector<TimedLabel> known = ContextPhones(phones, keys);
  Eigen::MatrixXd y = model.Synthesize(known, times);
  if (known.size() != phones.size()) InterpolateUncovered(known, times, &y);
  return y;
}

}  // namespace facemo::learn
