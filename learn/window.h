// A second learned co-articulation model beside the paper's (docs/learn.md, "window model"):
// sliding-window regression over phone labels, after Taylor et al. (SIGGRAPH 2017), in its
// linear form. Each output frame is predicted from the phones around it: a window of
// 2 * half_width + 1 slots, `step_s` apart and centred on the frame, each slot holding the share
// of its span that every phone (and every phone's viseme class, the back-off for phones that
// training never saw) occupies. The lip frame is a ridge regression on those shares:
//   x_t = mean + sum_k a_tk w_k,   W = argmin sum_t ||x_t - mean - A_t W||^2 + ridge ||W||^2
// (solved once, by Cholesky of the normal equations). Anticipation and carry-over are whatever
// the data showed at each offset; the shares change continuously as phone boundaries cross the
// slots, so the output is continuous in time.
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/labels.h"
#include "learn/lip_take.h"

namespace facemo::learn {

struct WindowOptions {
  double step_s = 0.02;  // slot spacing and width, s
  int half_width = 6;    // slots each side of the frame (6 x 0.02 s: +-130 ms)
  int phone_parts = 3;   // and the phone at the frame by the part of it the frame is in (0: no)
  double ridge = 100.0;  // penalty on the weights (frame-share units)
  // Throws facemo::Error naming the option and its allowed range.
  void Check() const;
};

class WindowModel {
 public:
  WindowOptions options;
  int dimensions = 0;                   // lip coordinates (3 x markers)
  Eigen::VectorXd mean;                 // of the training frames, mm
  std::vector<std::string> vocabulary;  // phones, then "=class" entries; index = feature row
  Eigen::MatrixXd weights;              // (slots * vocabulary) x dimensions, mm per unit share
  int takes = 0, frames = 0;

  // Trajectories (dims x times.size(), mm) for phones with times (ARPAbet or any labels the
  // model was trained on; others contribute through their viseme class or not at all).
  Eigen::MatrixXd Synthesize(const std::vector<TimedLabel>& phones,
                             const std::vector<double>& times) const;

  // Feature blocks of `vocabulary` rows each: the slots, then the parts of the phone at the frame.
  int Blocks() const { return 2 * options.half_width + 1 + options.phone_parts; }

  nlohmann::json ToJson() const;
  static WindowModel FromJson(const nlohmann::json& j, const std::string& source);
};

// One model per ridge value of `ridges` (the normal equations are built once); the options'
// ridge is ignored. Throws facemo::Error when the takes have no phones inside valid frames.
std::vector<WindowModel> LearnWindowModels(const std::vector<LipTake>& takes,
                                           const WindowOptions& options,
                                           const std::vector<double>& ridges);
WindowModel LearnWindowModel(const std::vector<LipTake>& takes, const WindowOptions& options);

}  // namespace facemo::learn
