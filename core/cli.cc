#include "core/cli.h"

#include <csignal>

#include <cstdio>
#include <iostream>

#include "core/error.h"

namespace facemo {
CLI::Validator NonBlankText() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        return value.find_first_not_of(" \t\r\n") == std::string::npos
                   ? "expected words, found an empty text"
                   : "";
      },
      "");
}

CLI::Option* AddNegatedFlag(CLI::App& app, const std::string& name, bool& target,
                            const std::string& description) {
  return app.add_flag_callback(
      name, [&target] { target = false; }, description);
}

CLI::App* Cli::AddSubcommand(const std::string& name, const std::string& description) {
  app_.fallthrough();  // the common options before or after the subcommand
  CLI::App* sub = app_.add_subcommand(name, description);
  sub->footer("Also, before or after '" + name +
              "': -q/--quiet, -v/--verbose, --progress auto|bar|json|none, --version "
              "(facemo-" +
              verb_ + " --help)");
  return sub;
}

Cli::Cli(const std::string& verb, const std::string& description)
    : verb_(verb), app_(description, "facemo-" + verb) {
  app_.set_version_flag("--version", VersionString());
  app_.add_flag("-q,--quiet", quiet_, "print errors and warnings only");
  app_.add_flag("-v,--verbose", verbose_, "print more detail on stderr");
  app_.add_option("--progress", progress_mode_,
                  "progress display: auto (bar on a terminal), bar, json (lines on stderr, "
                  "docs/progress.md), none")
      ->check(CLI::IsMember({"auto", "bar", "json", "none"}))
      ->capture_default_str();
  app_.get_formatter()->column_width(34);
}

int Cli::Run(int argc, char** argv, const std::function<void()>& body) {
  // A full disk or quota (a file-size limit) must fail the write with an error, not kill us.
  signal(SIGXFSZ, SIG_IGN);
  try {
    app_.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app_.exit(e);  // prints help/version to stdout, errors to stderr
    return code == 0 ? kExitOk : kExitUsage;
  }
  SetLogLevel(quiet_ ? LogLevel::kQuiet : verbose_ ? LogLevel::kVerbose : LogLevel::kNormal);
  const ProgressMode mode = progress_mode_ == "bar"              ? ProgressMode::kBar
                            : progress_mode_ == "json"           ? ProgressMode::kJson
                            : progress_mode_ == "none" || quiet_ ? ProgressMode::kNone
                                                                 : ProgressMode::kAuto;
  progress_ = std::make_unique<Progress>(mode);
  try {
    body();
    progress_->End();
    std::cout.flush();
    return kExitOk;
  } catch (const std::exception& e) {
    progress_->End();
    std::cout.flush();
    std::fprintf(stderr, "facemo-%s: error: %s\n", verb_.c_str(), FormatErrorChain(e).c_str());
    if (IsUsageError(e)) {
      std::fprintf(stderr, "Run with --help for more information.\n");
      return kExitUsage;
    }
    return kExitFailure;
  }
}

}  // namespace facemo
