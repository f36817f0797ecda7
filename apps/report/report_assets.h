// The report's front end, embedded into the executable at build time by
// apps/report/embed_assets.cmake: the page template, our report script and
// the charting library (Apache ECharts from node_modules). Each array is
// followed by a NUL that its size does not count. The library is empty
// (size 0) when the build found no node_modules.
#pragma once

namespace lostplot::cli::report_assets {

extern const unsigned char kReportTemplate[];
extern const unsigned long kReportTemplateSize;
extern const unsigned char kReportScript[];
extern const unsigned long kReportScriptSize;
extern const unsigned char kReportLibrary[];
extern const unsigned long kReportLibrarySize;
// The library's version from its package.json, or "" when missing.
extern const char kReportLibraryVersion[];

}  // namespace lostplot::cli::report_assets
