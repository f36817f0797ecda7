// lostplot psd: the Welch PSD of a whole log, or one row per sliding window.
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "commands.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/log_psd.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot::cli {
namespace {

struct PsdArgs {
  std::string input;
  InputOptions input_options;
  double rate_hz = 0.0;
  int nperseg = 0;
  double window_s = 1.0;
  double hop_s = 0.1;
  bool sliding = false;
  std::string tail_hz = "4,10,25";
  std::vector<std::string> bands;
  std::string output;
};

struct Band {
  double low_hz, high_hz;
  std::string name;
};

Status ParseBands(const std::vector<std::string>& specs, std::vector<Band>* bands) {
  for (const std::string& spec : specs) {
    const auto colon = spec.find(':');
    double low, high;
    if (colon == std::string::npos || !ParseNumber(spec.substr(0, colon), &low) ||
        !ParseNumber(spec.substr(colon + 1), &high) || !(low >= 0.0) ||
        !(high >= low) || !std::isfinite(high)) {
      return Status::Invalid("--band '" + spec +
                             "': expected F1:F2 in Hz with 0 <= F1 <= F2, both finite");
    }
    bands->push_back({low, high, "band_" + FormatNumber(low) + "_" +
                                     FormatNumber(high) + "hz"});
  }
  return Status::Ok();
}

// The whole-log PSD, built a chunk at a time.
ChunkedPass WholeLogPass(const PsdArgs& args) {
  struct State {
    std::unique_ptr<LogPsdBuilder> builder;
    double rate_hz = 0.0;
    int length = 0;
    std::size_t samples = 0;
  };
  auto state = std::make_shared<State>();
  ChunkedPass pass;
  pass.begin = [&args, state](double rate_hz) {
    AnalyzerOptions defaults;
    defaults.signal.sample_rate_hz = rate_hz;
    defaults.signal.window_s = args.window_s;
    defaults.signal.segment_length = args.nperseg;
    Status status = defaults.Validate();
    if (!status.ok()) return status;
    state->rate_hz = rate_hz;
    state->length = defaults.SegmentLength();
    return LogPsdBuilder::Create(rate_hz, state->length, &state->builder);
  };
  pass.add = [state](const VelocityStream& chunk) {
    state->builder->Add(chunk.t_s.data(), chunk.vx_mps.data(),
                        chunk.vy_mps.data(), chunk.vz_mps.data(),
                        chunk.size());
    state->samples += chunk.size();
    return Status::Ok();
  };
  pass.finish = [&args, state]() {
    LogPsd psd;
    Status status = state->builder->Finish(args.input, &psd);
    if (!status.ok()) return status;
    std::string out = "f_hz,psd_x,psd_y,psd_z,psd_sum\n";
    for (std::size_t k = 0; k < psd.frequency_hz.size(); ++k) {
      AppendNumber(psd.frequency_hz[k], &out);
      for (double v : {psd.psd_x[k], psd.psd_y[k], psd.psd_z[k],
                       psd.psd_sum[k]}) {
        out += ',';
        AppendNumber(v, &out);
      }
      out += '\n';
    }
    Info("psd: " + args.input + ": " + std::to_string(state->samples) +
         " samples at " + FormatNumber(state->rate_hz) + " Hz, " +
         std::to_string(psd.segments) + " segments of " +
         std::to_string(state->length) + ", " +
         std::to_string(psd.dropouts.size()) + " dropouts");
    return WriteOutput(args.output, out);
  };
  return pass;
}

// One row per sliding window, a chunk at a time, written as it goes (a
// file through its temporary file, renamed at the end: memory does not grow
// with the log).
ChunkedPass SlidingPass(const PsdArgs& args) {
  struct State {
    std::unique_ptr<WindowAnalyzer> analyzer;
    std::vector<Band> bands;
    std::vector<double> tails;
    double rate_hz = 0.0, nyquist_hz = 0.0;
    std::unique_ptr<StreamedOutput> output;
    std::string out;  // Rows not yet handed to `output`.
    std::size_t windows = 0, dropouts = 0;
  };
  auto state = std::make_shared<State>();
  ChunkedPass pass;
  pass.begin = [&args, state](double rate_hz) {
    AnalyzerOptions options;
    options.signal.sample_rate_hz = rate_hz;
    options.signal.window_s = args.window_s;
    options.signal.hop_s = args.hop_s;
    options.signal.segment_length = args.nperseg;
    Status status = ParseBands(args.bands, &state->bands);
    if (!status.ok()) return status;
    status = WindowAnalyzer::Create(options, &state->analyzer);
    if (!status.ok()) return status;
    state->rate_hz = rate_hz;
    state->nyquist_hz = rate_hz / 2.0;
    std::vector<double> requested;
    if (!args.tail_hz.empty() && !ParseNumberList(args.tail_hz, &requested)) {
      return Status::Invalid("--tail-hz '" + args.tail_hz +
                             "': expected comma-separated frequencies in Hz");
    }
    for (double f : requested) {
      if (!(f >= 0.0)) {
        return Status::Invalid("--tail-hz '" + args.tail_hz +
                               "': frequencies must be >= 0 Hz");
      }
      if (f <= state->nyquist_hz) state->tails.push_back(f);
    }
    // Header.
    std::string& out = state->out;
    out = "t_end,speed_mps,total_power,centroid_hz,bandwidth_hz,entropy_bits";
    for (double f : state->tails) out += ",tail_" + FormatNumber(f) + "hz";
    for (const Band& band : state->bands) {
      for (const char* metric : {"_power", "_centroid_hz", "_bandwidth_hz",
                                 "_entropy_bits"}) {
        out += "," + band.name + metric;
      }
    }
    out += '\n';
    return StreamedOutput::Open(args.output.empty() ? "-" : args.output,
                                &state->output);
  };
  pass.add = [state](const VelocityStream& chunk) {
    WindowAnalyzer& analyzer = *state->analyzer;
    std::string& out = state->out;
    constexpr std::size_t kFlushBytes = 1 << 20;
    for (std::size_t i = 0; i < chunk.size(); ++i) {
      const PushEvent event = analyzer.Push(chunk.t_s[i], chunk.vx_mps[i],
                                            chunk.vy_mps[i], chunk.vz_mps[i]);
      if (event == PushEvent::kDropout) ++state->dropouts;
      if (event != PushEvent::kWindow) continue;
      ++state->windows;
      const WindowResult& r = analyzer.result();
      AppendNumber(r.t_end_s, &out);
      for (double v : {r.speed_mps, r.total_power, r.band.centroid_hz,
                       r.band.bandwidth_hz, r.band.entropy_bits}) {
        out += ',';
        AppendNumber(v, &out);
      }
      for (double f : state->tails) {
        out += ',';
        AppendNumber(
            BandPower(r.psd, r.bins, r.bin_width_hz, f, state->nyquist_hz),
            &out);
      }
      for (const Band& band : state->bands) {
        const BandMetrics m = ComputeBandMetrics(r.psd, r.bins, r.bin_width_hz,
                                                 band.low_hz, band.high_hz);
        for (double v :
             {m.power, m.centroid_hz, m.bandwidth_hz, m.entropy_bits}) {
          out += ',';
          AppendNumber(v, &out);
        }
      }
      out += '\n';
      if (out.size() >= kFlushBytes) {
        LOSTPLOT_RETURN_IF_ERROR(state->output->Write(out));
        out.clear();
      }
    }
    return Status::Ok();
  };
  pass.finish = [&args, state]() {
    const WindowAnalyzer& analyzer = *state->analyzer;
    Info("psd --sliding: " + args.input + ": " +
         std::to_string(state->windows) + " windows of " +
         std::to_string(analyzer.window_samples()) + " samples every " +
         std::to_string(analyzer.hop_samples()) + " at " +
         FormatNumber(state->rate_hz) + " Hz, " +
         std::to_string(state->dropouts) + " dropouts");
    LOSTPLOT_RETURN_IF_ERROR(state->output->Write(state->out));
    return state->output->Commit();
  };
  return pass;
}

// Reads the input whole (any format) and runs `pass` over it as one chunk.
Status RunWhole(const PsdArgs& args, const ChunkedPass& pass) {
  VelocityStream stream;
  Status status = LoadStream(args.input, args.input_options, &stream);
  if (!status.ok()) return status;
  const double rate_hz = ResolveRate(stream, args.rate_hz);
  if (!(rate_hz > 0.0)) {
    return Status::Input(args.input +
                         ": cannot tell the sample rate (fewer than two "
                         "samples); pass --rate");
  }
  status = pass.begin(rate_hz);
  if (!status.ok()) return status;
  LOSTPLOT_RETURN_IF_ERROR(pass.add(stream));
  return pass.finish();
}

// A binary log whose selection streams (StreamBinary; readers/STREAMING.md):
// its velocity in chunks into a pass begun at --rate or the first chunk's
// rate, run again at the whole log's median rate where that differs (as
// RunChunked does for a stream CSV); the readers' notes are said before the
// pass finishes, where reading whole says them. Sets *whole (and leaves no
// output) when the log is to be read whole.
Status RunBinaryChunked(const PsdArgs& args,
                        const std::function<ChunkedPass()>& make, bool* whole) {
  double rate_hz = args.rate_hz;
  for (int attempt = 0;; ++attempt) {
    ChunkedPass pass;
    bool begun = false;
    IntervalMedian median;
    std::vector<std::string> notes;
    const Status status = StreamBinary(
        args.input, args.input_options,
        [&](const VelocityStream& chunk) -> Status {
          for (double t : chunk.t_s) median.Add(t);
          if (!begun) {
            if (!(rate_hz > 0.0)) rate_hz = StreamRateHz(chunk);
            pass = make();
            if (rate_hz > 0.0) LOSTPLOT_RETURN_IF_ERROR(pass.begin(rate_hz));
            begun = true;
          }
          return rate_hz > 0.0 ? pass.add(chunk) : Status::Ok();
        },
        &notes, whole);
    if (*whole) return Status::Ok();
    // The second pass runs at the whole log's rate: nothing to verify.
    if (status.ok() && !(args.rate_hz > 0.0) && attempt == 0 && begun) {
      if (median.overflowed()) {
        *whole = true;
        return Status::Ok();
      }
      const double exact_hz = NominalRateHz(median.RateHz());
      if (exact_hz != rate_hz) {
        SayReadAgainAtRate(args.input, exact_hz, rate_hz);
        rate_hz = exact_hz;
        continue;
      }
    }
    SayReadNotes(notes);
    if (!status.ok()) return status;
    if (!(rate_hz > 0.0)) {
      return Status::Input(args.input +
                           ": cannot tell the sample rate (fewer than two "
                           "samples); pass --rate");
    }
    return pass.finish();
  }
}

}  // namespace

void AddPsdCommand(CLI::App* app, Runner* runner) {
  auto args = std::make_shared<PsdArgs>();
  CLI::App* command = app->add_subcommand(
      "psd",
      "Welch PSD of a velocity log ((m/s)^2/Hz), or band metrics per sliding "
      "window");
  command->footer(
      "Whole log: one row per frequency, columns f_hz,psd_x,psd_y,psd_z,psd_sum.\n"
      "--sliding: one row per window, columns t_end (s), speed_mps (mean |v|),\n"
      "total_power ((m/s)^2 over [0, fs/2]), centroid_hz, bandwidth_hz,\n"
      "entropy_bits (over [0, fs/2]), tail_<F>hz (power over [F, fs/2] for each\n"
      "--tail-hz), then <band>_power/_centroid_hz/_bandwidth_hz/_entropy_bits\n"
      "for each --band. Gaps over 2.5 sample periods reset the window.");
  command->add_option("input", args->input, "Velocity log (stream CSV)")
      ->required();
  AddInputOptions(command, &args->input_options);
  command->add_option("--rate", args->rate_hz,
                      "Sample rate, Hz (default: the input's median rate)")
      ->check(PositiveFinite());
  command->add_option("--nperseg", args->nperseg,
                      "Welch segment length L, samples (default N/2 of the 1 s "
                      "window; allowed N/2..N)");
  command->add_option("--window-s", args->window_s, "Window length, s")
      ->capture_default_str();
  command->add_option("--hop-s", args->hop_s, "Hop between windows, s")
      ->capture_default_str();
  CLI::Option* sliding =
      command->add_flag("--sliding", args->sliding, "One row per sliding window");
  // Options of --sliding only: given without it they would do nothing, so
  // they are refused (exit 2).
  command->add_option("--tail-hz", args->tail_hz,
                      "With --sliding: tail-power columns over [F, fs/2]")
      ->capture_default_str()
      ->needs(sliding);
  command->add_option("--band", args->bands,
                      "With --sliding: band metrics over F1:F2 Hz (repeatable)")
      ->expected(1)
      ->take_all()
      ->needs(sliding);
  command->add_option("-o,--output", args->output,
                      "Output CSV (default: standard output)");
  command->callback([args, runner] {
    *runner = [args]() -> Status {
      Status status = CheckOutputPaths({{"input", args->input}},
                                       {{"-o", args->output}});
      if (!status.ok()) return status;
      // A stream CSV file, or a binary log whose selection streams, is read
      // in chunks (bounded memory); every other input, or one whose
      // intervals cannot be counted, is read whole.
      auto make = [args] {
        return args->sliding ? SlidingPass(*args) : WholeLogPass(*args);
      };
      bool whole = true;
      if (StreamsInChunks(args->input, args->input_options)) {
        status = RunChunked(args->input, args->rate_hz, make, &whole);
        if (!status.ok() || !whole) return status;
      } else if (BinaryStreamsInChunks(args->input, args->input_options)) {
        status = RunBinaryChunked(*args, make, &whole);
        if (!status.ok() || !whole) return status;
      }
      return RunWhole(*args, make());
    };
  });
}

}  // namespace lostplot::cli
