// End-to-end tests of `lostplot report`: the page is written, then opened in
// headless Chromium (Debian's `chromium`), which must run it without a
// script error, draw every view, fetch nothing and paint a non-blank
// screenshot. The one-hour 200 Hz flight checks size, render time and that
// the display decimation keeps peaks.
//
// The page records its own state in #lostplot-status (apps/report/report.js):
// data-state, data-charts, data-ink (fraction of each chart's canvas that is
// not background), data-errors, data-blocked (requests the page's
// Content-Security-Policy refused), data-requests and data-render-ms.
//
// Set LOSTPLOT_REPORT_KEEP=DIR to keep the pages and screenshots in DIR.
#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace lostplot {
namespace {

using testing::CommandResult;
using testing::ReadText;
using testing::RunCommand;
using testing::RunLostplot;
using testing::TempDir;

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// A fault injected into a synthetic flight: [start, end) s and its name.
struct Fault {
  double start_s, end_s;
  std::string name;
};

// Writes a labelled stream CSV: smooth motion (speed 0.2..1.8 m/s) with a
// little low-passed noise; during faults, white noise of 0.3 m/s on vx and
// vy (label 1, the fault's name). `spike_at` >= 0 sets vx of that sample to
// (7.77, 0, 0) m/s (a peak the display must keep).
void WriteFlight(const std::string& path, double duration_s, double rate_hz,
                 const std::vector<Fault>& faults, unsigned seed,
                 long spike_at = -1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr) << path;
  std::fputs("t,vx,vy,vz,label,fault\n", f);
  const long n = std::lround(duration_s * rate_hz);
  double lx = 0.0, ly = 0.0, lz = 0.0;  // low-passed noise
  for (long i = 0; i < n; ++i) {
    const double t = i / rate_hz;
    const double speed = 1.0 + 0.8 * std::sin(2.0 * M_PI * t / 40.0);
    lx = 0.9 * lx + 0.1 * noise(rng);
    ly = 0.9 * ly + 0.1 * noise(rng);
    lz = 0.9 * lz + 0.1 * noise(rng);
    double vx = speed * std::cos(0.05 * t) + 0.02 * lx;
    double vy = speed * std::sin(0.05 * t) + 0.02 * ly;
    double vz = 0.1 * std::sin(2.0 * M_PI * 0.3 * t) + 0.02 * lz;
    const char* name = "";
    for (const Fault& fault : faults) {
      if (t >= fault.start_s && t < fault.end_s) {
        vx += 0.3 * noise(rng);
        vy += 0.3 * noise(rng);
        name = fault.name.c_str();
      }
    }
    if (i == spike_at) {
      vx = 7.77;
      vy = vz = 0.0;
    }
    std::fprintf(f, "%.4f,%.5f,%.5f,%.5f,%d,%s\n", t, vx, vy, vz,
                 name[0] ? 1 : 0, name);
  }
  std::fclose(f);
}

// Headless Chromium with a fresh profile and no network: every host name
// resolves to nothing, so not even the browser's own background requests
// leave the machine. Its shared memory goes to /tmp, not /dev/shm, which a
// container's or chroot's minimal /dev may lack (Chromium aborts there).
std::string Chromium(const std::string& profile) {
  return "chromium --headless --no-sandbox --disable-gpu --disable-dev-shm-usage "
         "--disable-background-networking --disable-quic --no-first-run "
         "--disable-component-update --disable-sync --disable-extensions "
         "--host-resolver-rules='MAP * ~NOTFOUND' --user-data-dir=" +
         Quote(profile) + " ";
}

bool HaveChromium() { return RunCommand("command -v chromium").exit_code == 0; }

// The attributes of #lostplot-status in a dumped DOM.
std::map<std::string, std::string> PageStatus(const std::string& dom) {
  std::map<std::string, std::string> attrs;
  const std::size_t at = dom.find("<div id=\"lostplot-status\"");
  if (at == std::string::npos) return attrs;
  const std::string tag = dom.substr(at, dom.find('>', at) - at);
  const std::regex attr(R"re(([a-z-]+)="([^"]*)")re");
  for (std::sregex_iterator it(tag.begin(), tag.end(), attr), end; it != end;
       ++it) {
    attrs[(*it)[1]] = (*it)[2];
  }
  return attrs;
}

// "id=0.25 id2=0.5" -> {id: 0.25, id2: 0.5}.
std::map<std::string, double> InkByChart(const std::string& text) {
  std::map<std::string, double> ink;
  std::istringstream in(text);
  std::string item;
  while (in >> item) {
    const std::size_t eq = item.find('=');
    if (eq != std::string::npos) {
      ink[item.substr(0, eq)] = std::atof(item.c_str() + eq + 1);
    }
  }
  return ink;
}

// Opens `page` (with the URL fragment `fragment`, e.g. "all") and returns
// its status after the page settled.
std::map<std::string, std::string> OpenPage(const std::string& page,
                                            const std::string& profile,
                                            bool virtual_time,
                                            double* wall_s = nullptr,
                                            const std::string& fragment = "") {
  const auto start = std::chrono::steady_clock::now();
  const CommandResult r = RunCommand(
      Chromium(profile) + "--window-size=1400,1000 " +
      (virtual_time ? "--virtual-time-budget=5000 " : "") + "--dump-dom " +
      Quote("file://" + page + (fragment.empty() ? "" : "#" + fragment)) +
      " 2>/dev/null");
  if (wall_s) {
    *wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
  }
  EXPECT_EQ(r.exit_code, 0) << "chromium failed on " << page;
  return PageStatus(r.out);
}

// Non-white fraction and number of distinct colours (6 bits per channel)
// of a PNG, or -1 when it cannot be read.
struct Picture {
  double ink = -1.0;
  int colours = 0;
  int width = 0, height = 0;
};

Picture ReadPicture(const std::string& path) {
  Picture p;
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) return p;
  image.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> pixels(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) {
    return p;
  }
  p.width = static_cast<int>(image.width);
  p.height = static_cast<int>(image.height);
  std::set<int> colours;
  long ink = 0;
  const long n = static_cast<long>(image.width) * image.height;
  for (long i = 0; i < n; ++i) {
    const unsigned char* px = &pixels[3 * i];
    if (px[0] < 240 || px[1] < 240 || px[2] < 240) ++ink;
    colours.insert((px[0] >> 2) << 12 | (px[1] >> 2) << 6 | (px[2] >> 2));
  }
  p.ink = static_cast<double>(ink) / n;
  p.colours = static_cast<int>(colours.size());
  return p;
}

void Keep(const std::string& file, const std::string& name) {
  const char* keep = std::getenv("LOSTPLOT_REPORT_KEEP");
  if (keep == nullptr || keep[0] == '\0') return;
  RunCommand("mkdir -p " + Quote(keep) + " && cp " + Quote(file) + " " +
             Quote(std::string(keep) + "/" + name));
}

// The chart ids every page must have, for `inputs` inputs.
std::vector<std::string> ExpectedCharts(int inputs) {
  std::vector<std::string> ids = {"chart-psd-healthy", "chart-psd-faulty",
                                  "chart-calibration", "chart-pr"};
  for (int i = 0; i < inputs; ++i) {
    ids.push_back("chart-timeline-" + std::to_string(i));
    ids.push_back("chart-spectrogram-" + std::to_string(i));
  }
  return ids;
}

// Checks a settled page: no error, nothing fetched or blocked, every chart
// drawn with ink.
void ExpectHealthyPage(const std::map<std::string, std::string>& status,
                       int inputs) {
  ASSERT_FALSE(status.empty()) << "no #lostplot-status in the DOM";
  EXPECT_EQ(status.at("data-state"), "ok")
      << "errors: " << status.at("data-errors")
      << " blocked: " << status.at("data-blocked");
  EXPECT_EQ(status.at("data-errors"), "");
  EXPECT_EQ(status.at("data-blocked"), "");
  EXPECT_EQ(status.at("data-requests"), "0");
  const std::map<std::string, double> ink = InkByChart(status.at("data-ink"));
  for (const std::string& id : ExpectedCharts(inputs)) {
    ASSERT_EQ(ink.count(id), 1u)
        << id << " missing; charts: " << status.at("data-charts");
    EXPECT_GT(ink.at(id), 0.02) << id << " looks blank";
  }
}

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!HaveChromium()) {
      FAIL() << "Debian's chromium is missing: scripts/setup installs it "
                "(scripts/packages.txt)";
    }
    healthy_ = dir_.File("healthy.csv");
    faulty_ = dir_.File("faulty.csv");
    config_ = dir_.File("config.yaml");
    WriteFlight(healthy_, 240.0, 200.0, {}, 1);
    WriteFlight(faulty_, 90.0, 200.0,
                {{20, 28, "lidar_degeneracy"},
                 {50, 53, "imu_spikes"},
                 {70, 78, "camera_blur"}},
                2);
    const CommandResult c =
        RunLostplot("calibrate -q --name synthetic " + Quote(healthy_) +
                    " -o " + Quote(config_));
    ASSERT_EQ(c.exit_code, 0) << c.err;
  }

  TempDir dir_;
  std::string healthy_, faulty_, config_;
};

// The commands of the README's "Report" section (its first sh block), with
// `lostplot` made the executable under test and out/smoke a fresh folder.
std::vector<std::string> ReadmeReportCommands(const std::string& out_dir) {
  const std::string readme =
      ReadText(std::string(LOSTPLOT_SOURCE_DIR) + "/README.md");
  std::vector<std::string> commands;
  const std::size_t section = readme.find("\n## Report");
  if (section == std::string::npos) return commands;
  const std::size_t begin = readme.find("```sh\n", section);
  const std::size_t end = readme.find("```", begin + 6);
  if (begin == std::string::npos || end == std::string::npos) return commands;
  std::istringstream lines(readme.substr(begin + 6, end - begin - 6));
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    EXPECT_EQ(line.rfind("lostplot ", 0), 0u) << line;
    line = Quote(LOSTPLOT_EXE) + line.substr(8);
    for (std::size_t at; (at = line.find("out/smoke")) != std::string::npos;) {
      line.replace(at, 9, out_dir);
    }
    commands.push_back(line);
  }
  return commands;
}

TEST_F(ReportTest, SmokeCampaignReportOpensOfflineWithEveryViewDrawn) {
  // GIVEN the smoke campaign, calibrated on its healthy runs, evaluated and
  // reported as the README shows.
  const std::string out = dir_.File("smoke");
  const std::vector<std::string> commands = ReadmeReportCommands(out);
  ASSERT_EQ(commands.size(), 4u) << "README: Report section not found";
  for (const std::string& command : commands) {
    const CommandResult r =
        RunCommand("cd " + Quote(LOSTPLOT_SOURCE_DIR) + " && " + command);
    ASSERT_EQ(r.exit_code, 0) << command << "\n" << r.err;
  }
  const std::string page = out + "/report.html";
  const std::string html = ReadText(page);
  ASSERT_FALSE(html.empty());
  const int runs = std::atoi(
      RunCommand("ls " + Quote(out + "/streams") + " | wc -l").out.c_str());
  ASSERT_GT(runs, 1);
  // The page forbids every request and inlines its library.
  EXPECT_NE(html.find("Content-Security-Policy"), std::string::npos);
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  Keep(page, "smoke.html");

  // WHEN Chromium opens it with #all THEN it runs cleanly and draws every
  // view.
  const auto status =
      OpenPage(page, dir_.File("profile1"), true, nullptr, "all");
  ExpectHealthyPage(status, runs);
  EXPECT_EQ(status.at("data-pending"), "");

  // AND opened plainly, it draws what is in view and defers the per-input
  // charts further down (this many inputs), still without error.
  const auto lazy = OpenPage(page, dir_.File("profile3"), true);
  ASSERT_FALSE(lazy.empty());
  EXPECT_EQ(lazy.at("data-state"), "ok") << lazy.at("data-errors");
  EXPECT_NE(lazy.at("data-pending").find("chart-spectrogram-"),
            std::string::npos);
  EXPECT_NE(lazy.at("data-charts").find("chart-psd-healthy"),
            std::string::npos);

  // AND a screenshot of the whole page is far from blank.
  const std::string shot = dir_.File("smoke.png");
  const CommandResult r = RunCommand(
      Chromium(dir_.File("profile2")) +
      "--hide-scrollbars --window-size=1400,5000 --virtual-time-budget=5000 "
      "--screenshot=" +
      Quote(shot) + " " + Quote("file://" + page + "#all") + " 2>/dev/null");
  ASSERT_EQ(r.exit_code, 0);
  Keep(shot, "smoke.png");
  const Picture picture = ReadPicture(shot);
  EXPECT_EQ(picture.width, 1400);
  EXPECT_GT(picture.ink, 0.15) << "screenshot mostly white";
  EXPECT_GT(picture.colours, 200) << "screenshot has too few colours";
}

TEST_F(ReportTest, SyntheticReportWithEvaluationShowsFaultsAndTable) {
  // GIVEN a config, an evaluation JSON and a report of two inputs.
  const std::string metrics = dir_.File("metrics.json");
  CommandResult r = RunLostplot("evaluate -q " + Quote(faulty_) + " --config " +
                                Quote(config_) + " --json " + Quote(metrics));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string page = dir_.File("report.html");
  r = RunLostplot("report " + Quote(faulty_) + " " + Quote(healthy_) +
                  " --config " + Quote(config_) + " --eval " + Quote(metrics) +
                  " -o " + Quote(page));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("written to"), std::string::npos) << r.err;
  const std::string html = ReadText(page);
  // THEN the fault names, the evaluation's table and its source are there.
  EXPECT_NE(html.find("lidar_degeneracy"), std::string::npos);
  EXPECT_NE(html.find("\"rule\":\"relative 0.5 % + 1.5 % FP threshold\""),
            std::string::npos);
  EXPECT_NE(html.find("metrics.json (lostplot evaluate)"), std::string::npos);
  Keep(page, "synthetic.html");
  // AND the page opens cleanly with both inputs' views.
  const auto status = OpenPage(page, dir_.File("profile"), true);
  ExpectHealthyPage(status, 2);
}

TEST_F(ReportTest, WithoutEvaluationTheReportComputesItsOwnTable) {
  // GIVEN a report of labelled inputs without --eval
  const std::string page = dir_.File("own.html");
  const CommandResult r = RunLostplot(
      "report -q " + Quote(faulty_) + " --config " + Quote(config_) + " -o " +
      Quote(page));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = ReadText(page);
  // THEN its Table I comes from the labelled windows (fixed cut-offs and the
  // label-free rules), and no evaluation is claimed
  EXPECT_NE(html.find("Computed by the report from the labelled windows"),
            std::string::npos);
  EXPECT_EQ(html.find("(lostplot evaluate)"), std::string::npos);
  EXPECT_NE(html.find("\"evaluation\":null"), std::string::npos);
  EXPECT_NE(html.find("\"rule\":\"fixed\""), std::string::npos);
  EXPECT_NE(html.find("+ 1.5 % FP threshold\""), std::string::npos);
}

TEST_F(ReportTest, RequestAndScriptErrorFromThePageAreCaught) {
  // GIVEN a report page with one external image added (a request the page
  // must never make; to loopback, so nothing could leave even if allowed)
  // and a script that throws.
  const std::string page = dir_.File("report.html");
  CommandResult r = RunLostplot("report -q " + Quote(faulty_) + " --config " +
                                Quote(config_) + " -o " + Quote(page));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string html = ReadText(page);
  const std::size_t body = html.find("<main id=\"views\">");
  ASSERT_NE(body, std::string::npos);
  html.insert(body,
              "<img src=\"http://127.0.0.1:9/x.png\">"
              "<script>throw new Error('planted failure');</script>");
  const std::string tampered = dir_.File("tampered.html");
  testing::WriteText(tampered, html);
  // WHEN Chromium opens it THEN the check that guards the real page fails.
  const auto status = OpenPage(tampered, dir_.File("profile"), true);
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(status.at("data-state"), "error");
  EXPECT_NE(status.at("data-blocked").find("127.0.0.1"), std::string::npos)
      << status.at("data-blocked");
  // AND so does the check for uncaught script errors.
  EXPECT_NE(status.at("data-errors").find("planted failure"), std::string::npos)
      << status.at("data-errors");
}

TEST_F(ReportTest, HourLongFlightStaysSmallKeepsPeaksAndRenders) {
  // GIVEN a one-hour 200 Hz flight with 30 faults and one 7.77 m/s spike.
  const std::string flight = dir_.File("hour.csv");
  std::vector<Fault> faults;
  for (int k = 0; k < 30; ++k) {
    faults.push_back(
        {60.0 + 115.0 * k, 68.0 + 115.0 * k, "fault_" + std::to_string(k)});
  }
  WriteFlight(flight, 3600.0, 200.0, faults, 3, 360001);
  const std::string page = dir_.File("hour.html");
  const auto start = std::chrono::steady_clock::now();
  const CommandResult r =
      RunLostplot("report -q " + Quote(flight) + " --config " + Quote(config_) +
                  " -o " + Quote(page));
  const double write_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = ReadText(page);
  // THEN the page stays under 10 MB.
  EXPECT_LT(html.size(), 10u * 1000 * 1000);
  // AND the speed series, reduced to min/max per column, keeps the spike.
  const std::size_t speed = html.find("\"speed\":{\"t\":[");
  ASSERT_NE(speed, std::string::npos);
  const std::size_t values = html.find("\"v\":[", speed);
  const std::string series =
      html.substr(values, html.find(']', values) - values);
  EXPECT_NE(series.find("7.77"), std::string::npos) << "the peak was lost";
  EXPECT_LT(std::count(series.begin(), series.end(), ','), 2 * 3000 + 10);
  Keep(page, "hour.html");

  // AND Chromium draws every chart of it. How fast is not asserted here (a
  // timed test fails on a loaded machine); the render time is printed and
  // recorded for the record only.
  double wall_s = 0.0;
  const auto status = OpenPage(page, dir_.File("profile"), false, &wall_s);
  ExpectHealthyPage(status, 1);
  const double render_ms =
      status.empty() ? -1.0 : std::atof(status.at("data-render-ms").c_str());
  std::cout << "[ measure  ] 1 h 200 Hz flight: report " << html.size() / 1024
            << " KiB written in " << write_s << " s; rendered in " << render_ms
            << " ms (Chromium run " << wall_s << " s)\n";
  RecordProperty("report_bytes", static_cast<int>(html.size()));
  RecordProperty("render_ms", static_cast<int>(render_ms));
}

TEST_F(ReportTest, ErrorsHaveTheirExitCodes) {
  const std::string page = dir_.File("r.html");
  // A missing config: exit 3 or 4, and no page.
  CommandResult r =
      RunLostplot("report " + Quote(faulty_) + " --config " +
                  Quote(dir_.File("none.yaml")) + " -o " + Quote(page));
  EXPECT_TRUE(r.exit_code == 3 || r.exit_code == 4) << r.exit_code << r.err;
  EXPECT_FALSE(testing::FileExists(page));
  // An evaluation file that is not evaluate's JSON: exit 3.
  const std::string bad = dir_.File("bad.json");
  testing::WriteText(bad, "{\"windows\": 3}\n");
  r = RunLostplot("report " + Quote(faulty_) + " --config " + Quote(config_) +
                  " --eval " + Quote(bad) + " -o " + Quote(page));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("pr_auc"), std::string::npos) << r.err;
  EXPECT_FALSE(testing::FileExists(page));
  // A missing input: exit 3.
  r = RunLostplot("report " + Quote(dir_.File("none.csv")) + " --config " +
                  Quote(config_) + " -o " + Quote(page));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  // No -o: a usage error.
  r = RunLostplot("report " + Quote(faulty_) + " --config " + Quote(config_));
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

TEST_F(ReportTest, ProgressOnlyWhenAsked) {
  const std::string page = dir_.File("r.html");
  // Through a pipe (as here): no progress line.
  CommandResult r = RunLostplot("report " + Quote(faulty_) + " --config " +
                                Quote(config_) + " -o " + Quote(page));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << r.err;
  // Forced (as on a terminal): files and the name being worked on.
  r = RunCommand("LOSTPLOT_PROGRESS=always '" + std::string(LOSTPLOT_EXE) +
                 "' report " + Quote(faulty_) + " --config " + Quote(config_) +
                 " -o " + Quote(page));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("\rreport: analysing: 0/1 files (0 %) faulty.csv"),
            std::string::npos)
      << r.err;
  // --quiet: nothing at all.
  r = RunLostplot("report -q " + Quote(faulty_) + " --config " +
                  Quote(config_) + " -o " + Quote(page));
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.err, "");
}

}  // namespace
}  // namespace lostplot
