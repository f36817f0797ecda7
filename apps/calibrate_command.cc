// lostplot calibrate: learn a detector config from healthy logs.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "distributed.h"
#include "progress.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/calib/imu_channel.h"
#include "lostplot/base/sha256.h"
#include "lostplot/calib/speed_model.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/number_format.h"

namespace lostplot::cli {
namespace {

struct CalibrateArgs {
  std::vector<std::string> inputs;
  InputOptions input_options;
  std::string output = "-";
  std::string name;
  std::string cutoff = "detectable";
  double fp_rate = 0.015;
  double bin_width_mps = 0.1;
  bool per_bin_threshold = false;
  bool speed_model = false;
  std::string threshold_pooling = "next-flight";
  std::string extrapolated_threshold = "scaled";
  bool no_held_out_check = false;
  double rate_hz = 0.0;
  double window_s = 1.0;
  double hop_s = 0.1;
  int nperseg = 0;
  std::string stats_out;
  double imu_latency_s = 0.0;
};

// The IMU channel's calibration (the config's `imu:` block) when every
// input carries the IMU columns; otherwise the channel stays off and the
// message says why.
Status CalibrateImu(const CalibrateArgs& args,
                    std::vector<VelocityStream>* streams,
                    DetectorConfig* config) {
  std::vector<const VelocityStream*> healthy;
  for (std::size_t i = 0; i < streams->size(); ++i) {
    std::string missing;
    if (!HasImuColumns((*streams)[i], &missing)) {
      if (!missing.empty()) {
        return Status::Input(args.inputs[i] + ": IMU columns missing: " +
                             missing + " (beside the ones present)");
      }
      Info(std::string("calibrate: the IMU channel is off (") + args.inputs[i] +
           " has no IMU columns qw,qx,qy,qz,ax,ay,az,wx,wy,wz)");
      return Status::Ok();
    }
    LOSTPLOT_RETURN_IF_ERROR(ShiftImuColumns(args.imu_latency_s, &(*streams)[i]));
    healthy.push_back(&(*streams)[i]);
  }
  ImuChannelSpec spec;
  LOSTPLOT_RETURN_IF_ERROR(
      calib::CalibrateImuSpec(healthy, *config, ImuResidualOptions(), &spec));
  spec.latency_s = args.imu_latency_s;
  config->imu = std::move(spec);
  return Status::Ok();
}

// The short table: per populated or in-range bin, then the threshold.
std::string SummaryTable(const DetectorConfig& c,
                         const calib::CalibrationSummary& s) {
  std::string out;
  out += "calibrate: " + std::to_string(c.provenance.inputs.size()) +
         " inputs, " + std::to_string(s.windows) + " windows, " +
         std::to_string(s.healthy_windows) + " healthy, " +
         std::to_string(s.excluded_faulty_windows) +
         " labelled faulty and left out\n";
  out += "cut-off rule " + std::string(CutoffRuleName(c.cutoff.rule));
  if (c.cutoff.rule == CutoffRule::kRelative) out += " " + FormatNumber(c.cutoff.fraction);
  if (c.cutoff.rule == CutoffRule::kAbsolute) out += " " + FormatNumber(c.cutoff.power_m2_s2) + " (m/s)^2";
  if (c.cutoff.rule == CutoffRule::kFixed) out += " " + FormatNumber(c.cutoff.fixed_hz) + " Hz";
  if (c.cutoff.rule == CutoffRule::kDetectable && s.detectable.bin >= 0) {
    out += " (one cut-off for every bin)";
  }
  out += ", fallback " + std::string(FallbackMethodName(c.fallback)) + "\n";
  const bool per_bin = c.threshold_rule == ThresholdRule::kPerBin;
  out += "  bin     speed_mps  healthy  cutoff_hz" +
         std::string(per_bin ? "  threshold_m2_s2" : "") + "  extrapolated\n";
  const int last = std::max(s.highest_healthy_bin, 0);
  for (int b = 0; b <= last && b < static_cast<int>(c.bins.size()); ++b) {
    const SpeedBin& bin = c.bins[b];
    out += PadLeft(std::to_string(b), 5) + "  " +
           PadLeft(Fixed(bin.speed_min_mps, 2) + "-" + Fixed(bin.speed_max_mps, 2), 12) +
           PadLeft(std::to_string(bin.healthy_windows), 9) +
           PadLeft(Fixed(bin.cutoff_hz, 2), 11);
    if (per_bin) out += PadLeft(Sci(bin.threshold_m2_s2), 17);
    out += std::string("  ") +
           (bin.extrapolated
                ? std::string("yes (") + BinSourceName(bin.cutoff_source) + ")"
                : "no") +
           "\n";
  }
  if (last + 1 < static_cast<int>(c.bins.size())) {
    const SpeedBin& first = c.bins[last + 1];
    const SpeedBin& end = c.bins.back();
    out += "  bins " + std::to_string(last + 1) + "-" +
           std::to_string(c.bins.size() - 1) + " (" +
           Fixed(first.speed_min_mps, 2) + "-" + Fixed(end.speed_max_mps, 2) +
           " m/s): no healthy window, extrapolated (" +
           BinSourceName(first.cutoff_source) + "), cut-off " +
           Fixed(first.cutoff_hz, 2) + " to " + Fixed(end.cutoff_hz, 2) +
           " Hz; faster windows use the last bin\n";
  }
  if (c.cutoff.rule == CutoffRule::kDetectable && s.detectable.bin >= 0) {
    // sigma per axis of the white noise: density d over three axes at fs.
    const double sigma = std::sqrt(s.detectable.level[0] * c.signal.sample_rate_hz / 6.0);
    out += "detectable cut-off " + Fixed(s.detectable.bin * c.signal.sample_rate_hz / c.signal.segment_length, 2) +
           " Hz: the median window crosses the threshold with added white velocity noise of " +
           Sci(s.detectable.level[0]) + " (m/s)^2/Hz (" + Sci(sigma) +
           " m/s per axis) or jumps of level " + Sci(s.detectable.level[1]) +
           "; chosen by " +
           (s.detectable.per_flight
                ? "the per-flight minimax regret over " + std::to_string(s.detectable.flights) +
                      " flights" +
                      (s.detectable.degenerate_flights > 0
                           ? " (" + std::to_string(s.detectable.degenerate_flights) +
                                 " left out: zero level)"
                           : std::string())
                : std::string("the envelope rule")) +
           ", regret " + Fixed(s.detectable.regret, 3) + " (next candidate " +
           Fixed(s.detectable.runner_up_regret, 3) + "), threshold proxy from " +
           (s.detectable_flights > 0 ? std::to_string(s.detectable_flights) + " flights"
                                     : std::string("all windows")) + "\n";
  }
  out += "threshold " + Sci(c.threshold_m2_s2) + " (m/s)^2 (" +
         (per_bin ? "per-bin where a bin has " +
                        std::to_string(c.min_threshold_windows) +
                        " windows, scaled by " + FormatNumber(s.per_bin_scale)
                  : std::string("pooled")) +
         ", fp-rate " + FormatNumber(c.fp_rate) + "): flags " +
         std::to_string(s.flagged_healthy_windows) + " of " +
         std::to_string(s.healthy_windows) + " healthy calibration windows (" +
         Fixed(100.0 * s.calibration_flagged_fraction, 3) + " %)\n";
  if (c.threshold_pooling != ThresholdPooling::kWindows) {
    out += std::string(c.threshold_pooling == ThresholdPooling::kNextFlight
                           ? "meant for the next flight"
                           : "pooled over flights") +
           ": " + std::to_string(c.pooling_flights) +
           " flights, flight-effect spread " + Fixed(c.flight_spread_log, 3) +
           " (ln), threshold x " + Fixed(c.flight_factor, 3) +
           " the windows-pooled one\n";
  }
  int beyond = 0;
  for (const SpeedBin& bin : c.bins) beyond += bin.extrapolated && std::isfinite(bin.threshold_m2_s2) && !per_bin;
  if (beyond > 0) {
    out += "beyond the calibrated speeds: " + std::to_string(beyond) +
           " extrapolated bins take the threshold x (speed / calibrated top speed)^2\n";
  }
  if (s.held_out_inputs > 0) {
    out += s.held_out_folds == static_cast<int>(c.provenance.inputs.size())
               ? "held-out check (each input flagged by a calibration on the "
                 "others alone):\n"
               : "held-out check (" + std::to_string(s.held_out_folds) +
                     " folds, input i in fold i mod " +
                     std::to_string(s.held_out_folds) +
                     ", each flagged by a calibration without its fold):\n";
    for (const InputProvenance& in : c.provenance.inputs) {
      out += "  " +
             (std::isnan(in.held_out_flagged_fraction)
                  ? std::string("     -  ")
                  : PadLeft(Fixed(100.0 * in.held_out_flagged_fraction, 2), 6) +
                        " %") +
             "  " + in.path + "\n";
    }
    out += "  expected on a new flight: " + Fixed(100.0 * s.held_out_mean_fraction, 2) +
           " % (sd " + Fixed(100.0 * s.held_out_sd_fraction, 2) + " %, max " +
           Fixed(100.0 * s.held_out_max_fraction, 2) + " %, leave-one-flight-out) against the nominal " +
           Fixed(100.0 * c.fp_rate, 2) + " %";
    out += "\n";
  }
  if (c.has_imu()) {
    out += "imu channel: " + std::to_string(c.imu.healthy_windows) +
           " healthy windows scored, " +
           std::to_string(c.imu.bin_median_m2_s4.size()) +
           " bins, threshold " + FormatNumber(c.imu.threshold) +
           " on score / bin median, joint threshold " +
           FormatNumber(c.imu.joint_threshold) +
           " on the larger ratio (fp-rate " + FormatNumber(c.fp_rate) +
           " of the healthy windows together), latency " +
           FormatNumber(c.imu.latency_s) + " s\n";
  }
  if (c.speed_model.present) {
    out += "speed model: " + std::to_string(c.speed_model.fitted_bins) +
           " bins fitted, cut-off RMS " + Fixed(c.speed_model.cutoff_rms_hz, 2) +
           " Hz, log10 threshold RMS " +
           Fixed(c.speed_model.log10_threshold_rms, 3) + "\n";
  }
  return out;
}

Status Run(const CalibrateArgs& args) {
  calib::CalibratorOptions options;
  options.estimator = args.name;
  options.signal.sample_rate_hz = args.rate_hz;
  options.signal.window_s = args.window_s;
  options.signal.hop_s = args.hop_s;
  options.signal.segment_length = args.nperseg;
  options.bin_width_mps = args.bin_width_mps;
  options.fp_rate = args.fp_rate;
  options.per_bin_threshold = args.per_bin_threshold;
  options.speed_model = args.speed_model;
  options.held_out_check = !args.no_held_out_check;
  Status status = ParseThresholdOptions(args.threshold_pooling,
                                        args.extrapolated_threshold, &options);
  if (!status.ok()) return status;
  options.tool_version = LOSTPLOT_VERSION;
  options.created_utc = UtcNowText();
  // With --stats-out, -o is not written (statistics instead of a config).
  status = CheckOutputPaths(
      Named("input", args.inputs),
      {args.stats_out.empty()
           ? NamedPath{"-o", args.output.empty() ? "-" : args.output}
           : NamedPath{"--stats-out", args.stats_out}});
  if (!status.ok()) return status;
  status = ParseCutoffSpec(args.cutoff, &options.cutoff);
  if (!status.ok()) return status;
  status = options.Validate();
  if (!status.ok()) return status;
  if (args.speed_model && !calib::SpeedModelAvailable()) {
    return Status::Unavailable(
        "--speed-model needs Ceres, which this build does not have");
  }
  // Statistics instead of a config: apps/distributed.h.
  if (!args.stats_out.empty()) {
    return RunCalibrationDistributed(args.inputs, args.input_options, options,
                                     args.stats_out, args.imu_latency_s);
  }
  // Read every input and hash it for the provenance.
  std::vector<VelocityStream> streams(args.inputs.size());
  std::vector<calib::CalibrationInput> inputs(args.inputs.size());
  Progress progress("calibrate", static_cast<double>(args.inputs.size()), "files");
  // Under mpirun/srun the ranks read the inputs (apps/distributed.h).
  MpiRead mpi_read;
  status = ReadInputsOverMpi(args.inputs, args.input_options, &streams,
                             &inputs, &mpi_read);
  if (!status.ok() || mpi_read.done) return status;
  for (std::size_t i = 0; !mpi_read.used && i < args.inputs.size(); ++i) {
    progress.Update(static_cast<double>(i), args.inputs[i]);
    status = LoadStream(args.inputs[i], args.input_options, &streams[i]);
    if (!status.ok()) return status;
    inputs[i].stream = &streams[i];
    inputs[i].path = args.inputs[i];
    status = Sha256File(args.inputs[i], &inputs[i].sha256);
    if (!status.ok()) inputs[i].sha256.clear();  // A folder (ROS 2): no hash.
  }
  progress.Finish();
  DetectorConfig config;
  calib::CalibrationSummary summary;
  // The same log twice would count one flight twice (and pass the held-out
  // check by construction).
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (!inputs[i].sha256.empty() && inputs[i].sha256 == inputs[j].sha256) {
        return Status::Input(inputs[i].path + ": identical to " + inputs[j].path +
                             " (SHA-256 " + inputs[i].sha256.substr(0, 12) +
                             "...): give each flight once");
      }
    }
  }
  status = calib::Calibrate(inputs, options, &config, &summary);
  if (!status.ok()) return status;
  if (!summary.flights_note.empty()) Warning("calibrate: " + summary.flights_note);
  if (summary.held_out_inputs > 0 && summary.held_out_mean_fraction > 2.0 * options.fp_rate) {
    Warning("calibrate: the held-out check flags " +
            Fixed(100.0 * summary.held_out_mean_fraction, 2) +
            " % of a new flight on average (over twice the nominal " +
            Fixed(100.0 * options.fp_rate, 2) +
            " %): the flights differ more than their windows; calibrate on more varied healthy flights");
  }
  status = CalibrateImu(args, &streams, &config);
  if (!status.ok()) return status;
  status = config.Validate();
  if (!status.ok()) return status;
  const bool to_stdout = args.output.empty() || args.output == "-";
  status = WriteOutput(args.output, FormatDetectorConfig(config));
  if (!status.ok()) return status;
  if (!GlobalVerbosity().quiet) {
    const std::string table = SummaryTable(config, summary);
    if (to_stdout) {
      std::fputs(table.c_str(), stderr);
    } else {
      std::fputs(table.c_str(), stdout);
      std::fflush(stdout);
    }
  }
  return Status::Ok();
}

}  // namespace

void AddCalibrateCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* command = app->add_subcommand(
      "calibrate", "Learn a detector config from healthy velocity logs");
  command->footer(
      "Windows whose input label (or truth columns, 0.2 m/s rule) says faulty\n"
      "are left out. The default cut-off (detectable) is one f_co for every\n"
      "bin, where an added disturbance is most detectable (calib/DETECTABLE.md);\n"
      "the paper's rules per 0.1 m/s speed bin stay (--cutoff relative, ...);\n"
      "bins with fewer than 20 healthy windows take the nearest populated bin\n"
      "below (or the speed model) and are marked extrapolated, and beyond the\n"
      "calibrated speeds their threshold grows with speed squared. The default\n"
      "threshold (next-flight) is respected by every input flight and expected\n"
      "to hold on a new one; --threshold-pooling windows is the paper's quantile\n"
      "of all windows. Prints a per-bin table and, with two or more inputs,\n"
      "the held-out check: what a calibration on the other inputs flags of\n"
      "each one.");
  command->add_option("inputs", args->inputs, "Healthy velocity logs")
      ->required();
  AddInputOptions(command, &args->input_options);
  CLI::Option* output = command->add_option(
      "-o,--output", args->output, "Config YAML to write (default: standard output)");
  command->add_option("--name", args->name, "Estimator name to record");
  command->add_option("--cutoff", args->cutoff,
                      "detectable (one cut-off, the most detectable disturbance; "
                      "per-flight minimax regret) | detectable-envelope (the previous "
                      "default) | relative[:FRACTION] | absolute[:POWER] | fixed:HZ")
      ->capture_default_str();
  command->add_option("--fp-rate", args->fp_rate,
                      "Healthy fraction the threshold lets through, (0, 0.5]")
      ->capture_default_str();
  command->add_option("--bin-width", args->bin_width_mps,
                      "Speed bin width, m/s")
      ->capture_default_str();
  command->add_flag("--per-bin-threshold", args->per_bin_threshold,
                    "A threshold per speed bin where it has >= 200 windows");
  command->add_flag("--speed-model", args->speed_model,
                    "Fit a monotone speed model (Ceres) for sparse bins");
  command->add_option("--threshold-pooling", args->threshold_pooling,
                      "next-flight (respected by every flight and expected on a new one) | "
                      "windows (the paper: fp-rate of all calibration windows) "
                      "| flights (expected fp-rate on a new flight)")
      ->capture_default_str();
  command->add_option("--extrapolated-threshold", args->extrapolated_threshold,
                      "scaled (beyond the calibrated speeds x speed^2) | global (the paper)")
      ->capture_default_str();
  command->add_flag("--no-held-out-check", args->no_held_out_check,
                    "Skip the leave-one-input-out check");
  command->add_option("--rate", args->rate_hz,
                      "Sample rate, Hz (default: the first input's median)")
      ->check(PositiveFinite());
  command->add_option("--window-s", args->window_s, "Window length, s")
      ->capture_default_str();
  command->add_option("--hop-s", args->hop_s, "Hop between windows, s")
      ->capture_default_str();
  command->add_option("--nperseg", args->nperseg,
                      "Welch segment length L, samples (default N/2)");
  command->add_option("--imu-latency", args->imu_latency_s,
                      "IMU-to-estimator latency subtracted from the IMU's "
                      "stamps, s, [-1, 1]; written to the config's imu block")
      ->capture_default_str();
  command->add_option("--stats-out", args->stats_out,
                      "Write the mergeable statistics (lostplot merge) instead "
                      "of a config")
      ->excludes(output);
  command->callback([args, runner] {
    // Library messages name option fields; the user typed flags.
    *runner = [args]() -> Status { return WithFlagNames(Run(*args)); };
  });
}

}  // namespace lostplot::cli
