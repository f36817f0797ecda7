// lostplot: tells when a state estimator has lost the plot.
//
// The entry point only builds the command line, runs the chosen subcommand
// and maps its Status to a documented exit code.
#include <exception>
#include <iostream>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "lostplot/base/number_format.h"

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
    // A first word that names no subcommand is said as such (CLI11 would
    // say "a subcommand is required").
    if (argc > 1 && argv[1][0] != '-') {
      std::string names;
      bool known = false;
      for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
        known = known || sub->get_name() == argv[1];
        names += (names.empty() ? "" : ", ") + sub->get_name();
      }
      if (!known) {
        std::cerr << "lostplot: error: unknown subcommand '"
                  << lostplot::EscapeBytes(argv[1]) << "'; the subcommands are: "
                  << names << " (lostplot --help)\n";
        return kExitUsage;
      }
    }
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
      // Never raw bytes of a hostile input on the terminal.
      std::cerr << "lostplot: error: " << lostplot::EscapeBytes(status.message()) << '\n';
      return ExitCodeFor(status);
    }
  } catch (const std::exception& e) {
    std::cerr << "lostplot: internal error: " << e.what() << '\n';
    return kExitInternal;
  }
  return kExitOk;
}
