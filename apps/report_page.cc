// The HTML page of `lostplot report` (apps/report_page.h).
#include "report_page.h"

#include <string_view>
#include <utility>

#include "report_assets.h"

namespace lostplot::cli {

std::string ReportLibraryVersion() {
  return report_assets::kReportLibraryVersion;
}

bool ReportFrontEndAvailable() { return report_assets::kReportLibrarySize > 0; }

Status RenderReportHtml(const std::string& json, std::string* html) {
  if (!ReportFrontEndAvailable()) {
    return Status::Unavailable(
        "report: the charting library was not found when lostplot was built; "
        "install it with `scripts/setup` (or `npm ci` in apps/report), then "
        "rebuild lostplot");
  }
  const std::string_view page(
      reinterpret_cast<const char*>(report_assets::kReportTemplate),
      report_assets::kReportTemplateSize);
  const std::string_view library(
      reinterpret_cast<const char*>(report_assets::kReportLibrary),
      report_assets::kReportLibrarySize);
  const std::string_view script(
      reinterpret_cast<const char*>(report_assets::kReportScript),
      report_assets::kReportScriptSize);
  // Each marker once, in the template only (never inside inserted text).
  const std::pair<std::string_view, std::string_view> parts[] = {
      {"@@LOSTPLOT_DATA@@", json},
      {"@@LOSTPLOT_ECHARTS@@", library},
      {"@@LOSTPLOT_REPORT_JS@@", script}};
  std::string out;
  out.reserve(page.size() + json.size() + library.size() + script.size());
  std::size_t at = 0;
  for (const auto& [marker, text] : parts) {
    const std::size_t found = page.find(marker, at);
    if (found == std::string_view::npos) {
      return Status::Invalid("internal: report template lacks " +
                             std::string(marker));
    }
    out.append(page.substr(at, found - at));
    out.append(text);
    at = found + marker.size();
  }
  out.append(page.substr(at));
  *html = std::move(out);
  return Status::Ok();
}

}  // namespace lostplot::cli
