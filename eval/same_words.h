// A reference beside the methods where the training data holds the test's own words: the train
// takes that say the same phones (XRMB's other repetitions, Haskins' other speaking rate),
// time-warped onto the test take's phone boundaries and averaged. It predicts from the phone
// timing as every method does, but from recordings of the very same words instead of a model,
// so it tells how much of the error no phone-driven predictor can remove (the speaker's own
// variation between renditions) (docs/eval.md, "same words").
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "learn/lip_take.h"

namespace facemo::eval {

// The take's own phones: those whose middle frame is valid (a masked take's span), pauses left
// out, stress digits dropped.
std::vector<TimedLabel> SpokenPhones(const learn::LipTake& take);

// The train takes whose spoken phones match the test's with at most `max_edits` of its phones
// substituted, inserted or deleted (edit distance / test phones), each mapped onto the test's
// time axis piecewise-linearly between the boundaries of the matched phones (held outside the
// first and last), averaged over the takes valid at each frame; the frames none is valid at are
// interpolated between their neighbours. nullopt when no train take matches.
std::optional<Eigen::MatrixXd> SameWordsReference(const learn::LipTake& test,
                                                  const std::vector<learn::LipTake>& train,
                                                  double max_edits = 0.1);

}  // namespace facemo::eval
