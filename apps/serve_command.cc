// lostplot serve: watch several estimators live (stdin or UDP on
// 127.0.0.1), one JSON line per decision and per health change, and learn
// new configs while told the vehicle is healthy. All logic is in
// lostplot::service; this only parses arguments and handles signals.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>

#include "commands.h"
#include "lostplot/service/service_config.h"
#include "lostplot/service/service_runner.h"

namespace lostplot::cli {
namespace {

struct ServeArgs {
  std::string config_path;
  bool learn = false;
  int udp_port = -1;
};

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop.store(true); }

// Writes a whole line to stdout at once (unbuffered: flushed at once).
void WriteLine(std::string_view line) {
  const char* data = line.data();
  std::size_t left = line.size();
  while (left > 0) {
    const ssize_t n = write(STDOUT_FILENO, data, left);
    if (n <= 0) return;
    data += n;
    left -= static_cast<std::size_t>(n);
  }
}

Status RunServe(const ServeArgs& args) {
  service::ServiceConfig config;
  Status status = service::LoadServiceConfig(args.config_path, &config);
  if (!status.ok()) return status;
  if (args.udp_port >= 0) {
    config.input.source = service::InputSource::kUdp;
    config.input.udp_port = args.udp_port;
    if (config.input.on_full == service::OverflowPolicy::kBlock) {
      config.input.on_full = service::OverflowPolicy::kDrop;
    }
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  service::RunOptions options;
  options.service.learn_all = args.learn;
  options.service.tool_version = std::string("lostplot ") + LOSTPLOT_VERSION;
  options.stop = &g_stop;
  options.version = LOSTPLOT_VERSION;
  return service::RunService(config, options, WriteLine);
}

}  // namespace

void AddServeCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* command = app->add_subcommand(
      "serve",
      "Watch several estimators live: samples tagged with the estimator's name "
      "on stdin or UDP (127.0.0.1 only) as CSV (name,t,vx,vy,vz) or JSON lines; "
      "one JSON line per decision and per health change on stdout. Control "
      "lines: !status, !healthy,NAME|*,on|off, !commit,NAME|*, "
      "!reload,NAME,PATH, !reset_stats,NAME|*. Ends at the end of stdin or on "
      "SIGINT/SIGTERM. Exit codes: 4 when the service config or a detector "
      "config does not load (or, with --learn, a commit fails), 3 when the UDP "
      "port cannot be bound.");
  command->add_option("--config", args->config_path, "Service config YAML (SERVICE.yaml)")
      ->required();
  command->add_flag("--learn", args->learn,
                    "Learn on every estimator for the whole run and commit at the end");
  command->add_option("--udp-port", args->udp_port,
                      "Read UDP datagrams on 127.0.0.1:PORT instead of the config's "
                      "input (0 = a free port, reported in the start line)")
      ->check(CLI::Range(0, 65535));
  command->callback([args, runner] { *runner = [args] { return RunServe(*args); }; });
}

}  // namespace lostplot::cli
