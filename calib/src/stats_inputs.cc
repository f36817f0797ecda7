#include "lostplot/calib/stats_inputs.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#include "lostplot/calib/calibrator.h"
#include "lostplot/base/file_io.h"
#include "lostplot/base/number_format.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot::calib {
namespace {

AnalyzerOptions AnalyzerOf(const StatsGeometry& g) {
  AnalyzerOptions a;
  a.signal = g.signal;
  a.compute_band_metrics = false;
  return a;
}

// An input's rate must be the statistics' within kSampleRateTolerance.
Status CheckStatsRate(const std::string& path, double rate_hz,
                      const StatsGeometry& g) {
  if (!(std::fabs(rate_hz - g.signal.sample_rate_hz) <=
        kSampleRateTolerance * g.signal.sample_rate_hz)) {
    return Status::Input(path + ": sample rate " + FormatNumber(rate_hz) +
                         " Hz differs from the calibration rate " +
                         FormatNumber(g.signal.sample_rate_hz) +
                         " Hz by more than 1 %; calibrate each rate apart");
  }
  return Status::Ok();
}

// The IMU scores of a stream's windows, by the index of their last sample.
struct ImuWindowSource {
  bool on = false;
  std::vector<double> residual[3];
  int window_samples = 0, baseline_samples = 0;
  double Score(std::size_t end) const {
    return ImuWindowScore(residual, static_cast<std::int64_t>(end), window_samples,
                          baseline_samples);
  }
};

// Off when `stats` has no IMU block or the stream none of the columns; an
// error naming `path` for some of the columns without the others or broken
// values. The block's latency is applied to a copy of the columns.
Status PrepareImuScores(const VelocityStream& stream, const std::string& path,
                        const CalibrationStats& stats, ImuWindowSource* imu) {
  const ImuStats* block = stats.imu();
  std::string missing;
  if (block == nullptr || !HasImuColumns(stream, &missing)) {
    if (block != nullptr && !missing.empty()) {
      return Status::Input(path + ": IMU columns missing: " + missing +
                           " (beside the ones present)");
    }
    return Status::Ok();
  }
  const ImuStatsGeometry& g = block->geometry();
  const VelocityStream* source = &stream;
  VelocityStream shifted;
  if (g.latency_s != 0.0) {
    shifted = stream;
    LOSTPLOT_RETURN_IF_ERROR(ShiftImuColumns(g.latency_s, &shifted));
    source = &shifted;
  }
  Status status = ComputeImuResidual(*source, g.residual,
                                     stats.geometry().signal.max_gap_periods, imu->residual);
  if (!status.ok()) return Status::Input(status.message());
  AnalyzerOptions analyzer = AnalyzerOf(stats.geometry());
  imu->window_samples = analyzer.WindowSamples();
  imu->baseline_samples = ImuBaselineSamples(
      g.residual, MedianSampleRateHz(stream.t_s), imu->window_samples);
  imu->on = true;
  return Status::Ok();
}

// The intervals of the stream CSV file `path`, read in chunks.
Status CsvIntervalMedian(const std::string& path, std::size_t chunk_rows,
                         IntervalMedian* median) {
  std::unique_ptr<StreamCsvReader> reader;
  Status status = StreamCsvReader::Open(path, &reader);
  if (!status.ok()) return status;
  VelocityStream chunk;
  do {
    status = reader->Read(chunk_rows, &chunk);
    if (!status.ok()) return status;
    for (double t : chunk.t_s) median->Add(t);
  } while (chunk.size() > 0);
  return Status::Ok();
}

}  // namespace

Status StatsGeometryForRate(const StatsBuildOptions& options, double rate_hz,
                            StatsGeometry* geometry) {
  AnalyzerOptions analyzer;
  analyzer.signal = options.signal;
  analyzer.signal.sample_rate_hz = rate_hz;
  Status status = analyzer.Validate();
  if (!status.ok()) return Status::Invalid(status.message());
  *geometry =
      StatsGeometry::For(analyzer, options.bin_width_mps, options.speed_bins);
  return geometry->Validate();
}

double QuantizedFlightTimeS(double seconds) {
  constexpr double kUnitsPerSecond = 1048576.0;  // 2^20
  return std::round(seconds * kUnitsPerSecond) / kUnitsPerSecond;
}

Status AddStreamToStats(const VelocityStream& stream, const std::string& path,
                        const LabelOptions& labels, CalibrationStats* stats,
                        InputProvenance* provenance, double* flight_time_s) {
  const StatsGeometry& g = stats->geometry();
  const double rate_hz = StreamRateHz(stream);
  LOSTPLOT_RETURN_IF_ERROR(CheckStatsRate(path, rate_hz, g));
  // The detector's analyzer, one sample at a time (as AnalyzeStream does),
  // so that no window PSD is kept: memory is the stream's alone.
  std::unique_ptr<WindowAnalyzer> analyzer;
  Status status = WindowAnalyzer::Create(AnalyzerOf(g), &analyzer);
  if (!status.ok()) return Status::Input(path + ": " + status.message());
  // The calibrator's labels: faulty windows are left out and counted.
  const WindowLabeler labeler(stream, labels);
  // The IMU channel's scores of the same windows (imu_stats.h), when the
  // statistics have an IMU block and the stream the columns.
  ImuWindowSource imu;
  LOSTPLOT_RETURN_IF_ERROR(PrepareImuScores(stream, path, *stats, &imu));
  stats->BeginFlight();  // Every input is one flight.
  *provenance = InputProvenance();
  provenance->path = path;
  provenance->samples = static_cast<std::int64_t>(stream.size());
  for (std::size_t i = 0; i < stream.size(); ++i) {
    if (analyzer->Push(stream.t_s[i], stream.vx_mps[i], stream.vy_mps[i],
                       stream.vz_mps[i]) != PushEvent::kWindow) {
      continue;
    }
    const WindowResult& window = analyzer->result();
    ++provenance->windows;
    if (labeler.LabelEnding(window.t_end_s) == kLabelFaulty) {
      ++provenance->excluded_faulty_windows;
      stats->AddExcludedFaulty();
      continue;
    }
    ++provenance->healthy_windows;
    stats->AddWindow(window.speed_mps, window.psd, window.bins);
    if (imu.on) stats->mutable_imu()->AddWindow(window.speed_mps, imu.Score(i));
  }
  if (imu.on) stats->mutable_imu()->AddInput();
  *flight_time_s =
      stream.size() >= 2
          ? QuantizedFlightTimeS(stream.t_s.back() - stream.t_s.front())
          : 0.0;
  return Status::Ok();
}

Status CsvStreamRateHz(const std::string& path, std::size_t chunk_rows,
                       double* rate_hz, bool* whole) {
  *rate_hz = 0.0;
  *whole = false;
  IntervalMedian median;
  LOSTPLOT_RETURN_IF_ERROR(CsvIntervalMedian(path, chunk_rows, &median));
  *whole = median.overflowed();
  *rate_hz = NominalRateHz(median.RateHz());
  return Status::Ok();
}

Status AddCsvToStats(const std::string& path, const LabelOptions& labels,
                     std::size_t chunk_rows, CalibrationStats* stats,
                     InputProvenance* provenance, double* flight_time_s,
                     bool* whole, std::string* whole_reason) {
  (void)labels;  // Labelled inputs are read whole (see the header).
  *whole = false;
  if (whole_reason != nullptr) whole_reason->clear();
  std::unique_ptr<StreamCsvReader> reader;
  Status status = StreamCsvReader::Open(path, &reader);
  if (!status.ok()) return status;
  VelocityStream chunk;
  status = reader->Read(chunk_rows, &chunk);
  if (!status.ok()) return status;
  std::string imu_missing;
  const bool imu_on = stats->imu() != nullptr && HasImuColumns(chunk, &imu_missing);
  // Some IMU columns only are AddStreamToStats's error.
  if (chunk.has_label() || chunk.has_truth() ||
      (stats->imu() != nullptr && !imu_missing.empty())) {
    *whole = true;
    return Status::Ok();
  }
  if (imu_on && stats->imu()->geometry().latency_s != 0.0) {
    *whole = true;
    if (whole_reason != nullptr) {
      *whole_reason = "an IMU latency: each row's IMU moves by a step of the whole stream";
    }
    return Status::Ok();
  }
  std::unique_ptr<ChunkedStatsInput> input;
  LOSTPLOT_RETURN_IF_ERROR(ChunkedStatsInput::Create(path, stats, &input));
  if (imu_on) {
    // The first pass: the whole input's median rate, its rate checked
    // before the IMU rows as AddStreamToStats does (one reader at a time).
    reader.reset();
    chunk = VelocityStream();
    IntervalMedian median;
    LOSTPLOT_RETURN_IF_ERROR(CsvIntervalMedian(path, chunk_rows, &median));
    if (median.overflowed()) {
      *whole = true;
      return Status::Ok();
    }
    LOSTPLOT_RETURN_IF_ERROR(
        CheckStatsRate(path, NominalRateHz(median.RateHz()), stats->geometry()));
    LOSTPLOT_RETURN_IF_ERROR(input->EnableImu(median.RateHz()));
    status = StreamCsvReader::Open(path, &reader);
    if (status.ok()) status = reader->Read(chunk_rows, &chunk);
    if (!status.ok()) return status;
  }
  while (chunk.size() > 0) {
    LOSTPLOT_RETURN_IF_ERROR(input->Add(chunk));
    status = reader->Read(chunk_rows, &chunk);
    if (!status.ok()) return status;
  }
  return input->Finish(provenance, flight_time_s, whole);
}

Status ChunkedStatsInput::Create(const std::string& path, CalibrationStats* stats,
                                 std::unique_ptr<ChunkedStatsInput>* input) {
  std::unique_ptr<ChunkedStatsInput> in(new ChunkedStatsInput());
  in->path_ = path;
  in->stats_ = stats;
  const StatsGeometry& g = stats->geometry();
  Status status = WindowAnalyzer::Create(AnalyzerOf(g), &in->analyzer_);
  if (!status.ok()) return Status::Input(path + ": " + status.message());
  LOSTPLOT_RETURN_IF_ERROR(CalibrationStats::Create(g, &in->part_));
  // As AddStreamToStats (every input is one flight); without labels no
  // window is faulty.
  in->part_->BeginFlight();
  in->p_.path = path;
  *input = std::move(in);
  return Status::Ok();
}

Status ChunkedStatsInput::EnableImu(double median_rate_hz) {
  const ImuStats* block = stats_->imu();
  if (block == nullptr) return Status::Invalid(path_ + ": no IMU block to score into");
  const ImuStatsGeometry& g = block->geometry();
  LOSTPLOT_RETURN_IF_ERROR(g.residual.Validate());
  std::unique_ptr<ImuStats> part;
  LOSTPLOT_RETURN_IF_ERROR(ImuStats::Create(g, &part));
  part_->set_imu(std::move(part));
  imu_.reset(new ImuResidualChunks(g.residual, stats_->geometry().signal.max_gap_periods,
                                   median_rate_hz));
  // PrepareImuScores's window and baseline.
  imu_window_samples_ = AnalyzerOf(stats_->geometry()).WindowSamples();
  imu_baseline_samples_ = ImuBaselineSamples(g.residual, median_rate_hz, imu_window_samples_);
  // ImuWindowScore reads the window, its blocks and the row before them.
  const int intervals = imu_window_samples_ - 1;
  residual_keep_ = static_cast<std::size_t>(intervals) *
                       (1 + ImuBaselineBlocks(imu_window_samples_, imu_baseline_samples_)) +
                   1;
  return Status::Ok();
}

Status ChunkedStatsInput::Add(const VelocityStream& chunk) {
  if (chunk.size() == 0) return Status::Ok();
  if (imu_) {
    const Status rows = CheckImuRows(chunk, static_cast<std::size_t>(p_.samples));
    if (!rows.ok()) return Status::Input(rows.message());
    imu_->Add(chunk, chunk_residual_);
  }
  if (p_.samples == 0) first_t_s_ = chunk.t_s.front();
  for (std::size_t i = 0; i < chunk.size(); ++i) {
    median_.Add(chunk.t_s[i]);
    if (imu_) {
      // Keep the last residual_keep_ rows (trimmed at twice that).
      if (residual_[0].size() >= 2 * residual_keep_) {
        const std::size_t drop = residual_[0].size() - residual_keep_ + 1;
        for (auto& column : residual_) column.erase(column.begin(), column.begin() + drop);
        residual_first_ += static_cast<std::int64_t>(drop);
      }
      for (int k = 0; k < 3; ++k) residual_[k].push_back(chunk_residual_[k][i]);
    }
    if (analyzer_->Push(chunk.t_s[i], chunk.vx_mps[i], chunk.vy_mps[i],
                        chunk.vz_mps[i]) != PushEvent::kWindow) {
      continue;
    }
    const WindowResult& window = analyzer_->result();
    ++p_.windows;
    ++p_.healthy_windows;
    part_->AddWindow(window.speed_mps, window.psd, window.bins);
    if (imu_) {
      // AddStreamToStats's score of the window ending at input row `row`:
      // rows before the input's row 1 are none (ImuWindowScore's NaN), and
      // those kept start at least one row before the ones it reads.
      const std::int64_t row = p_.samples + static_cast<std::int64_t>(i);
      const std::int64_t reach = static_cast<std::int64_t>(residual_keep_) - 1;
      const double score =
          row - reach + 1 < 1
              ? std::numeric_limits<double>::quiet_NaN()
              : ImuWindowScore(residual_, row - residual_first_, imu_window_samples_,
                               imu_baseline_samples_);
      part_->mutable_imu()->AddWindow(window.speed_mps, score);
    }
  }
  p_.samples += static_cast<std::int64_t>(chunk.size());
  last_t_s_ = chunk.t_s.back();
  return Status::Ok();
}

Status ChunkedStatsInput::Finish(InputProvenance* provenance, double* flight_time_s,
                                 bool* whole) {
  *whole = false;
  if (median_.overflowed()) {
    *whole = true;
    return Status::Ok();
  }
  const double rate_hz = NominalRateHz(median_.RateHz());
  LOSTPLOT_RETURN_IF_ERROR(CheckStatsRate(path_, rate_hz, stats_->geometry()));
  if (imu_) part_->mutable_imu()->AddInput();
  LOSTPLOT_RETURN_IF_ERROR(stats_->Merge(*part_));
  *provenance = p_;
  *flight_time_s =
      p_.samples >= 2 ? QuantizedFlightTimeS(last_t_s_ - first_t_s_) : 0.0;
  return Status::Ok();
}

bool LooksLikeStats(const std::string& text) {
  return text.find("\nlostplot_calibration_stats ") != std::string::npos ||
         text.rfind("lostplot_calibration_stats ", 0) == 0;
}

Status MergeStatsFiles(const std::vector<std::string>& paths,
                       std::unique_ptr<CalibrationStats>* merged) {
  if (paths.empty()) return Status::Invalid("merge: no statistics file given");
  merged->reset();
  for (const std::string& path : paths) {
    std::string text;
    Status status = ReadFile(path, &text);
    if (!status.ok()) return Status::Input(status.message());
    std::unique_ptr<CalibrationStats> part;
    status = CalibrationStats::Parse(text, path, &part);
    if (!status.ok()) return Status::Input(status.message());
    if (!*merged) {
      *merged = std::move(part);
      continue;
    }
    status = (*merged)->Merge(*part);
    if (!status.ok()) {
      return Status::Input(path + ": " + status.message() + " (vs " +
                           paths.front() + ")");
    }
  }
  return Status::Ok();
}

}  // namespace lostplot::calib
