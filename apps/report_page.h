// The page of `lostplot report`: the report model's JSON
// (lostplot/evaluation/report.h) inlined into the template with the charting
// library and the report script, all embedded at build time
// (apps/report/report_assets.h).
#pragma once

#include <string>

#include "lostplot/base/status.h"

namespace lostplot::cli {

// Whether the charting library was embedded at build time (node_modules
// present when the executable was built).
bool ReportFrontEndAvailable();

// The version of the embedded charting library ("" when none).
std::string ReportLibraryVersion();

// The self-contained page: the template with `json`, the charting library
// and the report script inlined. Unavailable when the library was not
// embedded; the message says how to install it.
Status RenderReportHtml(const std::string& json, std::string* html);

}  // namespace lostplot::cli
