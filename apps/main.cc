// lostplot: tells when a state estimator has lost the plot.
//
// The entry point only builds the command line, runs the chosen subcommand
// and maps its Status to a documented exit code.
#include <exception>
#include <iostream>

#include "cli_common.h"
#include "commands.h"

namespace {

constexpr const char* kExitCodes =
    "Exit codes: 0 success, 1 internal error, 2 bad command line, 3 bad or "
    "unreadable input, 4 bad configuration, 5 output not written, 6 feature "
    "not built.";

}  // namespace

int main(int argc, char** argv) {
  using namespace lostplot::cli;
  CLI::App app{
      "lostplot: detect state-estimator failures from the high-frequency "
      "power of the estimated velocity."};
  app.footer(kExitCodes);
  app.set_version_flag("--version", LOSTPLOT_VERSION);
  app.require_subcommand(1);
  Verbosity& verbosity = GlobalVerbosity();
  app.add_flag("-q,--quiet", verbosity.quiet, "Print no progress or summary")
      ->configurable(false);
  app.add_flag("-v,--verbose", verbosity.verbose, "Print more detail");
  app.fallthrough();

  Runner runner;
  AddPsdCommand(&app, &runner);
  AddSimulateCommand(&app, &runner);
  AddCampaignCommand(&app, &runner);
  AddCalibrateCommand(&app, &runner);
  AddDetectCommand(&app, &runner);
  AddEvaluateCommand(&app, &runner);
  AddLabelCommand(&app, &runner);
  AddInspectCommand(&app, &runner);
  AddServeCommand(&app, &runner);
  AddReportCommand(&app, &runner);
  AddMergeCommand(&app, &runner);
  AddReplicateCommand(&app, &runner);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  if (!runner) {
    std::cerr << "lostplot: no subcommand\n";
    return kExitUsage;
  }
  try {
    const lostplot::Status status = runner();
    if (!status.ok()) {
      std::cerr << "lostplot: error: " << status.message() << '\n';
      return ExitCodeFor(status);
    }
  } catch (const std::exception& e) {
    std::cerr << "lostplot: internal error: " << e.what() << '\n';
    return kExitInternal;
  }
  return kExitOk;
}
