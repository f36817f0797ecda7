// The subcommands of the lostplot executable. Each Add*Command adds its
// subcommand to `app` and, when that subcommand is chosen, sets `*runner` to
// the work to do after parsing.
#pragma once

#include "cli_common.h"

namespace lostplot::cli {

void AddPsdCommand(CLI::App* app, Runner* runner);
void AddSimulateCommand(CLI::App* app, Runner* runner);
void AddCampaignCommand(CLI::App* app, Runner* runner);
void AddCalibrateCommand(CLI::App* app, Runner* runner);
void AddDetectCommand(CLI::App* app, Runner* runner);
void AddEvaluateCommand(CLI::App* app, Runner* runner);
void AddLabelCommand(CLI::App* app, Runner* runner);
void AddInspectCommand(CLI::App* app, Runner* runner);
void AddReportCommand(CLI::App* app, Runner* runner);
void AddServeCommand(CLI::App* app, Runner* runner);
void AddMergeCommand(CLI::App* app, Runner* runner);
void AddReplicateCommand(CLI::App* app, Runner* runner);

}  // namespace lostplot::cli
