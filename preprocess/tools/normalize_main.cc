// facemo-normalize TAKE -o TAKE_NORM: markers in a head frame (nose origin), head poses beside.
#include <cstdio>

#include "core/cli.h"
#include "preprocess/normalize.h"

int main(int argc, char** argv) {
  facemo::Cli cli("normalize",
                  "Remove rigid head motion: a least-squares rigid fit of the rigid markers (nose, "
                  "eye corners, "
                  "head band) onto a reference frame, per frame; writes the normalized take and "
                  "head_pose.csv.");
  facemo::preprocess::NormalizeOptions o;
  std::string input, output, reference;
  int64_t reference_frame = -1;
  auto& app = cli.app();
  app.add_option("take", input, "take folder to normalize")->required();
  app.add_option("-o,--out", output, "take folder to write")->required();
  app.add_option("--reference", reference,
                 "take whose frame defines the head frame (default: the input; use a "
                 "neutral take so that every take of a session shares one frame)");
  app.add_option("--reference-frame", reference_frame,
                 "frame index in the reference take (default: automatic, lips closed)");
  app.add_option("--rigid", o.rigid_markers, "rigid marker labels, space or comma separated")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--nose", o.nose_marker, "the marker at the origin")->capture_default_str();
  app.add_option("--smooth", o.pose_smoothing_s,
                 "Gaussian smoothing of the head poses, s (0: none)")
      ->capture_default_str();
  app.add_option("--max-rms", o.max_rms_mm, "fit residual, mm, above which a frame is flagged")
      ->capture_default_str();
  return cli.Run(argc, argv, [&] {
    if (reference_frame >= 0) o.reference_frame = reference_frame;
    std::optional<std::filesystem::path> ref;
    if (!reference.empty()) ref = reference;
    const auto s = facemo::preprocess::NormalizeTakeFolder(input, output, ref, o, cli.progress());
    std::printf("%s\n", output.c_str());
    facemo::LogInfo("normalized " + std::to_string(s.frames) + " frames (reference frame " +
                    std::to_string(s.reference_frame) + "), median fit residual " +
                    std::to_string(s.median_rms_mm) + " mm, " + std::to_string(s.flagged) +
                    " frames flagged");
  });
}
