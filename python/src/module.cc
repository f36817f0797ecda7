// lostplot._lostplot: the C++ engine bound for Python with pybind11 (issue
// 19). Every function calls the libraries the CLI calls (readers, Welch PSD,
// window analyzer, calibrator, detector, simulation); python/lostplot/
// __init__.py is the documented front of it.
//
// Memory: a Stream's arrays are read-only NumPy views of the C++ stream's
// columns (no copy); results are C++ vectors handed to NumPy without a copy.
// Errors: a failed Status becomes the exception class of its exit-code class
// with the library's message. The GIL is released while C++ reads, analyses,
// calibrates, detects or simulates.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cli_common.h"
#include "lostplot/calib/calibrator.h"
#include "lostplot/detector/labels.h"
#include "lostplot/base/sha256.h"
#include "lostplot/detector/band_metrics.h"
#include "lostplot/detector/black_box_detector.h"
#include "lostplot/detector/imu_consistency.h"
#include "lostplot/detector/detector.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/detector/log_psd.h"
#include "lostplot/base/number_format.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/window_analyzer.h"
#include "lostplot/evaluation/evaluation.h"
#include "lostplot/evaluation/evaluation_json.h"
#include "lostplot/readers/log_reader.h"
#include "lostplot/service/service.h"
#ifdef LOSTPLOT_HAVE_SIM
#include "lostplot/sim/config.h"
#include "lostplot/sim/simulation.h"
#endif

namespace py = pybind11;

namespace lostplot::python {
namespace {

// The exception classes, one per exit-code class (created in the module
// init, kept for the module's lifetime).
struct Exceptions {
  PyObject* error = nullptr;        // lostplot.Error (exit 1)
  PyObject* usage = nullptr;        // lostplot.UsageError (exit 2)
  PyObject* input = nullptr;        // lostplot.InputError (exit 3)
  PyObject* config = nullptr;       // lostplot.ConfigError (exit 4)
  PyObject* output = nullptr;       // lostplot.OutputError (exit 5)
  PyObject* unavailable = nullptr;  // lostplot.UnavailableError (exit 6)
};
Exceptions& Errors() {
  static Exceptions errors;
  return errors;
}

// Raises the exception of `status`'s class with its message. Needs the GIL.
[[noreturn]] void Raise(const Status& status) {
  const Exceptions& e = Errors();
  PyObject* type = e.error;
  switch (status.code()) {
    case StatusCode::kInvalidArgument: type = e.usage; break;
    case StatusCode::kInputError: type = e.input; break;
    case StatusCode::kConfigError: type = e.config; break;
    case StatusCode::kOutputError: type = e.output; break;
    case StatusCode::kUnavailable: type = e.unavailable; break;
    case StatusCode::kOk: break;
  }
  PyErr_SetString(type, status.message().c_str());
  throw py::error_already_set();
}

void Check(const Status& status) {
  if (!status.ok()) Raise(status);
}

// A NumPy array that owns `values` (moved, not copied).
template <typename T>
py::array_t<T> Owned(std::vector<T>&& values) {
  auto* held = new std::vector<T>(std::move(values));
  py::capsule owner(held, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>({static_cast<py::ssize_t>(held->size())}, {sizeof(T)},
                        held->data(), owner);
}

// A read-only view of `values`, kept alive by `base`.
template <typename T>
py::array View(const std::vector<T>& values, py::handle base) {
  py::array_t<T> array({static_cast<py::ssize_t>(values.size())}, {sizeof(T)},
                       values.data(), base);
  py::detail::array_proxy(array.ptr())->flags &=
      ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return std::move(array);
}

// A new (N, K) array whose column k is `columns[k]` (all of length N).
py::array_t<double> Stacked(std::initializer_list<const std::vector<double>*> columns) {
  const py::ssize_t n = static_cast<py::ssize_t>((*columns.begin())->size());
  py::array_t<double> out({n, static_cast<py::ssize_t>(columns.size())});
  auto o = out.mutable_unchecked<2>();
  py::ssize_t k = 0;
  for (const std::vector<double>* column : columns) {
    for (py::ssize_t i = 0; i < n; ++i) o(i, k) = (*column)[i];
    ++k;
  }
  return out;
}

// A Python Stream: the C++ stream (shared, immutable once made) and where it
// came from.
struct Stream {
  std::shared_ptr<const VelocityStream> stream;
  // The file it was read from ("" when made from arrays or simulated), for
  // the calibration provenance's SHA-256.
  std::string path;
  std::vector<std::string> notes;
  py::dict summary;  // Simulated streams: the run summary.
};

// The name the CLI gives an input in messages and outputs: the path it was
// read from, else the stream's source.
const std::string& NameOf(const Stream& s) {
  return s.path.empty() ? s.stream->source : s.path;
}

// A Stream from NumPy arrays (copied into the C++ stream's columns).
Stream StreamFromArrays(py::array_t<double, py::array::c_style | py::array::forcecast> t,
                        py::array_t<double, py::array::c_style | py::array::forcecast> v,
                        py::object label, py::object columns,
                        const std::string& source) {
  if (t.ndim() != 1) throw py::value_error("t must be one-dimensional (N,)");
  const py::ssize_t n = t.shape(0);
  if (v.ndim() != 2 || v.shape(0) != n || v.shape(1) != 3) {
    throw py::value_error("v must have shape (N, 3) with N = len(t)");
  }
  auto stream = std::make_shared<VelocityStream>();
  stream->source = source;
  stream->t_s.assign(t.data(), t.data() + n);
  auto vr = v.unchecked<2>();
  stream->vx_mps.resize(n);
  stream->vy_mps.resize(n);
  stream->vz_mps.resize(n);
  for (py::ssize_t i = 0; i < n; ++i) {
    stream->vx_mps[i] = vr(i, 0);
    stream->vy_mps[i] = vr(i, 1);
    stream->vz_mps[i] = vr(i, 2);
  }
  for (py::ssize_t i = 1; i < n; ++i) {
    if (!(stream->t_s[i] > stream->t_s[i - 1])) {
      Raise(Status::Input(source + ": t[" + std::to_string(i) + "] = " +
                          FormatNumber(stream->t_s[i]) +
                          " is not after the previous sample's " +
                          FormatNumber(stream->t_s[i - 1]) +
                          " (times must increase strictly)"));
    }
  }
  if (!label.is_none()) {
    auto l = py::array_t<double, py::array::c_style | py::array::forcecast>(label);
    if (l.ndim() != 1 || l.shape(0) != n) {
      throw py::value_error("label must have shape (N,) with N = len(t)");
    }
    stream->label.resize(n);
    for (py::ssize_t i = 0; i < n; ++i) {
      const double value = l.data()[i];
      if (value == 0.0) {
        stream->label[i] = kLabelHealthy;
      } else if (value == 1.0) {
        stream->label[i] = kLabelFaulty;
      } else if (value == -1.0 || std::isnan(value)) {
        stream->label[i] = kLabelUnknown;
      } else {
        Raise(Status::Input(source + ": label[" + std::to_string(i) + "] = " +
                            FormatNumber(value) +
                            ": expected 0, 1, -1 or NaN (unknown)"));
      }
    }
  }
  if (!columns.is_none()) {
    for (auto item : py::dict(columns)) {
      const std::string name = py::str(item.first);
      auto c = py::array_t<double, py::array::c_style | py::array::forcecast>(
          py::reinterpret_borrow<py::object>(item.second));
      if (c.ndim() != 1 || c.shape(0) != n) {
        throw py::value_error("columns['" + name +
                              "'] must have shape (N,) with N = len(t)");
      }
      std::vector<double> values(c.data(), c.data() + n);
      if (name == "vx_true") {
        stream->vx_true_mps = std::move(values);
      } else if (name == "vy_true") {
        stream->vy_true_mps = std::move(values);
      } else if (name == "vz_true") {
        stream->vz_true_mps = std::move(values);
      } else {
        stream->extra_names.push_back(name);
        stream->extra_columns.push_back(std::move(values));
      }
    }
    const bool any = stream->has_truth() || !stream->vy_true_mps.empty() ||
                     !stream->vz_true_mps.empty();
    if (any && (stream->vx_true_mps.empty() || stream->vy_true_mps.empty() ||
                stream->vz_true_mps.empty())) {
      throw py::value_error(
          "columns: give all three of vx_true, vy_true, vz_true or none");
    }
  }
  Stream result;
  result.stream = std::move(stream);
  return result;
}

// Reads a log of any format the CLI reads (as its LoadStream does).
Stream Read(const std::string& path, const std::string& topic, int instance,
            bool from_poses, const std::string& frame, const std::string& imu_topic) {
  if (!frame.empty() && frame != "body" && frame != "world") {
    Raise(Status::Invalid("frame must be None, 'body' or 'world', got '" +
                          frame + "'"));
  }
  readers::ReadOptions options;
  options.topic = topic;
  options.instance = instance;
  options.from_poses = from_poses;
  options.accept_world_frame = frame == "world";
  options.imu_topic = imu_topic;
  auto stream = std::make_shared<VelocityStream>();
  Stream result;
  Status status;
  {
    py::gil_scoped_release release;
    status = readers::ReadVelocity(path, options, stream.get(), &result.notes);
  }
  Check(status);
  result.stream = std::move(stream);
  result.path = path;
  return result;
}

// The sample rate to analyse at: `rate_hz` when given, else the stream's
// median rate as the CLI resolves it; refuses streams too short to tell.
double RateOf(const Stream& s, const py::object& rate_hz) {
  const VelocityStream& stream = *s.stream;
  const double requested = rate_hz.is_none() ? 0.0 : rate_hz.cast<double>();
  if (!rate_hz.is_none() && !(requested > 0.0)) {
    Raise(Status::Invalid("rate must be > 0 Hz, got " + FormatNumber(requested)));
  }
  const double rate = cli::ResolveRate(stream, requested);
  if (!(rate > 0.0)) {
    Raise(Status::Input(NameOf(s) +
                        ": cannot tell the sample rate (fewer than two "
                        "samples); pass rate"));
  }
  return rate;
}

// lostplot psd: the whole-log Welch PSD, f (K,) and (K, 4) x, y, z, sum.
py::tuple Psd(const Stream& s, const py::object& rate, int nperseg,
              double window_s) {
  const VelocityStream& stream = *s.stream;
  AnalyzerOptions options;
  options.signal.sample_rate_hz = RateOf(s, rate);
  options.signal.window_s = window_s;
  options.signal.segment_length = nperseg;
  Check(options.Validate());
  LogPsd psd;
  Status status;
  {
    py::gil_scoped_release release;
    status = ComputeLogPsd(stream, options.signal.sample_rate_hz,
                           options.SegmentLength(), &psd);
  }
  Check(status);
  py::array_t<double> p = Stacked({&psd.psd_x, &psd.psd_y, &psd.psd_z, &psd.psd_sum});
  return py::make_tuple(Owned(std::move(psd.frequency_hz)), p);
}

struct Band {
  double low_hz, high_hz;
  std::string name;
};

// lostplot psd --sliding: one entry per window, the CSV's columns by name.
py::dict Windows(const Stream& s, const std::vector<std::pair<double, double>>& band_list,
                 const std::vector<double>& tail_hz, const py::object& rate,
                 int nperseg, double window_s, double hop_s) {
  const VelocityStream& stream = *s.stream;
  AnalyzerOptions options;
  options.signal.sample_rate_hz = RateOf(s, rate);
  options.signal.window_s = window_s;
  options.signal.hop_s = hop_s;
  options.signal.segment_length = nperseg;
  std::vector<Band> bands;
  for (const auto& [low, high] : band_list) {
    if (!(low >= 0.0) || !(high >= low)) {
      Raise(Status::Invalid("band (" + FormatNumber(low) + ", " +
                            FormatNumber(high) +
                            "): expected (F1, F2) in Hz with 0 <= F1 <= F2"));
    }
    bands.push_back({low, high, "band_" + FormatNumber(low) + "_" +
                                    FormatNumber(high) + "hz"});
  }
  std::unique_ptr<WindowAnalyzer> analyzer;
  Check(WindowAnalyzer::Create(options, &analyzer));
  const double nyquist_hz = options.signal.sample_rate_hz / 2.0;
  std::vector<double> tails;
  for (double f : tail_hz) {
    if (!(f >= 0.0)) {
      Raise(Status::Invalid("tail_hz: frequencies must be >= 0 Hz, got " +
                            FormatNumber(f)));
    }
    if (f <= nyquist_hz) tails.push_back(f);
  }
  // Columns in the CLI's order: t_end, speed, total power, band metrics over
  // [0, fs/2], tails, then four metrics per band.
  const std::size_t fixed = 6, columns = fixed + tails.size() + 4 * bands.size();
  std::vector<std::vector<double>> data(columns);
  const std::size_t expected = stream.size() / analyzer->hop_samples() + 1;
  for (auto& column : data) column.reserve(expected);
  {
    py::gil_scoped_release release;
    for (std::size_t i = 0; i < stream.size(); ++i) {
      const PushEvent event = analyzer->Push(stream.t_s[i], stream.vx_mps[i],
                                             stream.vy_mps[i], stream.vz_mps[i]);
      if (event != PushEvent::kWindow) continue;
      const WindowResult& r = analyzer->result();
      data[0].push_back(r.t_end_s);
      data[1].push_back(r.speed_mps);
      data[2].push_back(r.total_power);
      data[3].push_back(r.band.centroid_hz);
      data[4].push_back(r.band.bandwidth_hz);
      data[5].push_back(r.band.entropy_bits);
      std::size_t c = fixed;
      for (double f : tails) {
        data[c++].push_back(BandPower(r.psd, r.bins, r.bin_width_hz, f, nyquist_hz));
      }
      for (const Band& band : bands) {
        const BandMetrics m = ComputeBandMetrics(r.psd, r.bins, r.bin_width_hz,
                                                 band.low_hz, band.high_hz);
        data[c++].push_back(m.power);
        data[c++].push_back(m.centroid_hz);
        data[c++].push_back(m.bandwidth_hz);
        data[c++].push_back(m.entropy_bits);
      }
    }
  }
  std::vector<std::string> names = {"t_end",        "speed_mps",    "total_power",
                                    "centroid_hz",  "bandwidth_hz", "entropy_bits"};
  for (double f : tails) names.push_back("tail_" + FormatNumber(f) + "hz");
  for (const Band& band : bands) {
    for (const char* metric : {"_power", "_centroid_hz", "_bandwidth_hz",
                               "_entropy_bits"}) {
      names.push_back(band.name + metric);
    }
  }
  py::dict result;
  for (std::size_t c = 0; c < columns; ++c) {
    result[py::str(names[c])] = Owned(std::move(data[c]));
  }
  return result;
}

// A detector config with, after calibrate(), what calibration did.
struct Config {
  DetectorConfig config;
  py::object summary = py::none();
};

Config LoadConfig(const std::string& path) {
  Config c;
  Check(LoadDetectorConfig(path, &c.config));
  return c;
}

Config ParseConfig(const std::string& yaml, const std::string& source) {
  Config c;
  Check(ParseDetectorConfig(yaml, source, &c.config));
  return c;
}

py::dict SummaryDict(const calib::CalibrationSummary& s) {
  py::dict d;
  d["windows"] = s.windows;
  d["healthy_windows"] = s.healthy_windows;
  d["excluded_faulty_windows"] = s.excluded_faulty_windows;
  d["flagged_healthy_windows"] = s.flagged_healthy_windows;
  d["calibration_flagged_fraction"] = s.calibration_flagged_fraction;
  d["populated_bins"] = s.populated_bins;
  d["highest_healthy_bin"] = s.highest_healthy_bin;
  d["per_bin_scale"] = s.per_bin_scale;
  d["flights_pooled"] = s.flights_pooled;
  d["flights_note"] = s.flights_note;
  d["held_out_inputs"] = s.held_out_inputs;
  d["held_out_folds"] = s.held_out_folds;
  d["held_out_mean_fraction"] = s.held_out_mean_fraction;
  return d;
}

// lostplot calibrate: `inputs` are Streams (or paths already read into
// Streams by the Python front), `cutoff` is parsed by the front into a rule
// and its value.
Config Calibrate(const std::vector<Stream>& inputs, const std::string& name,
                 const std::string& cutoff, double fp_rate,
                 bool per_bin_threshold, bool speed_model,
                 const std::string& threshold_pooling,
                 const std::string& extrapolated_threshold, bool held_out_check,
                 double bin_width_mps, const py::object& rate, double window_s,
                 double hop_s, int nperseg, const py::object& created_utc) {
  calib::CalibratorOptions options;
  options.estimator = name;
  options.signal.sample_rate_hz = rate.is_none() ? 0.0 : rate.cast<double>();
  options.signal.window_s = window_s;
  options.signal.hop_s = hop_s;
  options.signal.segment_length = nperseg;
  options.bin_width_mps = bin_width_mps;
  options.fp_rate = fp_rate;
  options.per_bin_threshold = per_bin_threshold;
  options.speed_model = speed_model;
  options.held_out_check = held_out_check;
  // The CLI's own parsers, so the rules and their messages are calibrate's.
  Check(cli::ParseThresholdOptions(threshold_pooling, extrapolated_threshold,
                                   &options));
  Check(cli::ParseCutoffSpec(cutoff, &options.cutoff));
  options.tool_version = LOSTPLOT_VERSION;
  options.created_utc =
      created_utc.is_none() ? UtcNowText() : created_utc.cast<std::string>();
  // Messages as calibrate words them (the same flags' names).
  Check(cli::WithFlagNames(options.Validate()));
  if (inputs.empty()) Raise(Status::Invalid("calibrate needs at least one input"));
  std::vector<calib::CalibrationInput> calibration(inputs.size());
  Config c;
  calib::CalibrationSummary summary;
  Status status;
  {
    py::gil_scoped_release release;
    // Provenance as the CLI records it: the path and the file's SHA-256.
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      calibration[i].stream = inputs[i].stream.get();
      calibration[i].path = NameOf(inputs[i]);
      if (!inputs[i].path.empty() &&
          !Sha256File(inputs[i].path, &calibration[i].sha256).ok()) {
        calibration[i].sha256.clear();  // A folder (ROS 2): no hash.
      }
    }
    status = calib::Calibrate(calibration, options, &c.config, &summary);
    if (status.ok()) status = c.config.Validate();
  }
  Check(cli::WithFlagNames(status));
  c.summary = SummaryDict(summary);
  return c;
}

// The decision of one row as the detect CSV has it (with the IMU channel
// on, also its columns).
struct DetectColumns {
  std::vector<double> t_end, speed, cutoff, score, threshold;
  std::vector<std::int32_t> bin;
  std::vector<std::int8_t> flagged, label;
  std::vector<std::string> status;
  std::vector<double> imu_score, imu_ratio, velocity_ratio, combined, joint_threshold;
  std::vector<std::int8_t> velocity_flagged;

  // `b` the black box's decision (nullptr: the velocity channel alone).
  void Add(const Decision& d, const BlackBoxDecision* b, double joint) {
    const double nan = std::nan("");
    t_end.push_back(d.t_end_s);
    speed.push_back(d.scored() ? d.speed_mps : nan);
    bin.push_back(d.scored() ? d.bin : -1);
    cutoff.push_back(d.scored() ? d.cutoff_hz : nan);
    score.push_back(d.scored() ? d.score_m2_s2 : nan);
    threshold.push_back(d.scored() ? d.threshold_m2_s2 : nan);
    flagged.push_back((b ? b->flagged : d.flagged) ? 1 : 0);
    status.push_back(DecisionStatusName(d.status));
    if (b == nullptr) return;
    // NaN where the CSV leaves a field empty.
    auto shown = [&](double v) { return d.scored() && std::isfinite(v) ? v : nan; };
    imu_score.push_back(shown(b->imu_score_m2_s4));
    imu_ratio.push_back(shown(b->imu_ratio));
    velocity_ratio.push_back(shown(b->velocity_ratio));
    combined.push_back(shown(b->combined));
    joint_threshold.push_back(joint);
    velocity_flagged.push_back(d.flagged ? 1 : 0);
  }
};

// lostplot detect FILE: one entry per decision, the CSV's columns by name
// (unscored decisions: NaN numbers and bin -1, as the CSV's empty fields);
// with the IMU channel on (the config's imu block and the stream's IMU
// columns) the black box's decisions and its columns, as the CLI's.
py::dict Detect(const Stream& s, const Config& c, const py::object& imu_latency) {
  const DetectorConfig& config = c.config;
  const double latency_s =
      imu_latency.is_none() ? config.imu.latency_s : imu_latency.cast<double>();
  // The stream as detect FILE scores it: with the channel on, a copy with
  // the IMU latency applied (some IMU columns without the others: an error).
  std::string missing;
  const bool columns = HasImuColumns(*s.stream, &missing);
  VelocityStream shifted;
  bool imu_on = false;
  if ((columns && config.has_imu()) || !missing.empty()) {
    shifted = *s.stream;
    std::string off_reason;
    Check(cli::PrepareImuChannel(NameOf(s), "the config", config, latency_s, &shifted, &imu_on,
                                 &off_reason));
  }
  const VelocityStream& stream = imu_on ? shifted : *s.stream;
  Check(CheckSampleRate(config, cli::ResolveRate(stream, 0.0), NameOf(s)));
  std::unique_ptr<Detector> detector;
  std::unique_ptr<BlackBoxDetector> black_box;
  if (imu_on) {
    Check(BlackBoxDetector::Create(config, config.imu, &black_box));
  } else {
    Check(Detector::Create(config, &detector));
  }
  const bool with_label = stream.has_label() || stream.has_truth();
  DetectColumns out;
  {
    py::gil_scoped_release release;
    const WindowLabeler labeler(stream, LabelOptions{});
    const cli::ImuColumnValues imu(stream);  // Read only with the channel on.
    for (std::size_t i = 0; i < stream.size(); ++i) {
      const double v[3] = {stream.vx_mps[i], stream.vy_mps[i], stream.vz_mps[i]};
      const Detector::PushResult r =
          imu_on ? black_box->Push(stream.t_s[i], v, imu.At(i)) : detector->Push(stream.t_s[i], v);
      if (r != Detector::PushResult::kDecision) continue;
      if (imu_on) {
        const BlackBoxDecision& b = black_box->decision();
        out.Add(b.velocity, &b, config.imu.joint_threshold);
      } else {
        out.Add(detector->decision(), nullptr, 0.0);
      }
      if (with_label) out.label.push_back(labeler.LabelEnding(out.t_end.back()));
    }
  }
  py::dict result;
  result["t_end"] = Owned(std::move(out.t_end));
  result["speed_mps"] = Owned(std::move(out.speed));
  result["bin"] = Owned(std::move(out.bin));
  result["cutoff_hz"] = Owned(std::move(out.cutoff));
  result["score"] = Owned(std::move(out.score));
  result["threshold"] = Owned(std::move(out.threshold));
  result["flagged"] = Owned(std::move(out.flagged)).attr("astype")("bool");
  result["status"] = py::array(py::cast(out.status)).attr("astype")("U12");
  if (imu_on) {
    result["imu_score"] = Owned(std::move(out.imu_score));
    result["imu_ratio"] = Owned(std::move(out.imu_ratio));
    result["velocity_ratio"] = Owned(std::move(out.velocity_ratio));
    result["combined"] = Owned(std::move(out.combined));
    result["joint_threshold"] = Owned(std::move(out.joint_threshold));
    result["velocity_flagged"] = Owned(std::move(out.velocity_flagged)).attr("astype")("bool");
  }
  if (with_label) result["label"] = Owned(std::move(out.label));
  return result;
}

py::dict BinsDict(const DetectorConfig& config) {
  std::vector<double> low, high, cutoff, threshold;
  std::vector<std::int64_t> healthy;
  std::vector<std::int8_t> extrapolated;
  std::vector<std::string> source;
  for (std::size_t b = 0; b < config.bins.size(); ++b) {
    const SpeedBin& bin = config.bins[b];
    low.push_back(bin.speed_min_mps);
    high.push_back(bin.speed_max_mps);
    healthy.push_back(bin.healthy_windows);
    cutoff.push_back(bin.cutoff_hz);
    threshold.push_back(config.BinThreshold(static_cast<int>(b)));
    extrapolated.push_back(bin.extrapolated ? 1 : 0);
    source.push_back(BinSourceName(bin.cutoff_source));
  }
  py::dict d;
  d["speed_min_mps"] = Owned(std::move(low));
  d["speed_max_mps"] = Owned(std::move(high));
  d["healthy_windows"] = Owned(std::move(healthy));
  d["cutoff_hz"] = Owned(std::move(cutoff));
  d["threshold_m2_s2"] = Owned(std::move(threshold));
  d["extrapolated"] = Owned(std::move(extrapolated)).attr("astype")("bool");
  d["source"] = py::array(py::cast(source));
  return d;
}

// One decision of the online detector as Python sees it: the velocity
// channel's decision and, with the IMU channel on, the black box's of the
// same window (what detect's CSV has in its IMU columns).
struct OnlineDecision {
  // flagged: the joint flag with the IMU channel on, else the velocity's.
  Decision decision;
  bool imu_on = false;
  // With imu_on: the scores, ratios and joint flag; joint.velocity.flagged
  // is the velocity channel's own (debounced) flag.
  BlackBoxDecision joint;
  double joint_threshold = 0.0;
};

// Keeps a one-estimator service's last decision (with the black box's) and
// its last `max_messages` reports, for the online detector with the IMU
// channel; older reports are counted, not kept.
class LastDecision : public service::ServiceListener {
 public:
  explicit LastDecision(std::size_t max_messages = 1000) : max_messages_(max_messages) {}

  void OnBlackBoxDecision(int, const BlackBoxDecision& joint) override {
    decision_.imu_on = true;
    decision_.joint = joint;
  }
  void OnDecision(int, const Decision& decision, service::Health) override {
    decision_.decision = decision;
    has_decision_ = true;
  }
  void OnHealthChange(int, double, service::Health, service::Health) override {}
  void OnError(const service::ServiceError& error) override {
    ++reports_;
    if (messages_.size() == max_messages_) {
      messages_.pop_front();
      ++dropped_;
    }
    messages_.push_back(error.message);
  }
  void OnConfig(int, const std::string&, const std::string&, double) override {}
  void OnLearning(int, bool, std::int64_t) override {}
  void OnCommit(int, const std::string&, const std::string&, const calib::StatsConfigSummary&,
                const DetectorConfig&) override {}
  void OnStatus(const service::ServiceStatus&) override {}

  // Forgets the last decision (before each sample).
  void Clear() {
    has_decision_ = false;
    decision_.imu_on = false;
  }
  bool has_decision() const { return has_decision_; }
  const OnlineDecision& decision() const { return decision_; }
  const std::deque<std::string>& messages() const { return messages_; }
  // Reports so far (kept or dropped), and those dropped.
  std::int64_t reports() const { return reports_; }
  std::int64_t dropped() const { return dropped_; }
  // The newest report when one came after the first `reports` ones, or
  // `otherwise`.
  std::string LastSince(std::int64_t reports, const std::string& otherwise) const {
    return reports_ > reports && !messages_.empty() ? messages_.back() : otherwise;
  }
  // The reports kept, which are then forgotten.
  std::vector<std::string> Take() {
    std::vector<std::string> out(messages_.begin(), messages_.end());
    messages_.clear();
    return out;
  }

 private:
  std::size_t max_messages_;
  OnlineDecision decision_;
  bool has_decision_ = false;
  std::deque<std::string> messages_;
  std::int64_t reports_ = 0, dropped_ = 0;
};

// The online detector for Python: one sample at a time. With the config's
// imu block the samples go through a one-estimator service::Service, as
// `serve` takes its lines (velocity, imu and att), so that the decisions
// are serve's; without it, through the velocity Detector.
class PyDetector {
 public:
  PyDetector(const Config& c, std::int64_t max_messages) : config_(c) {
    if (max_messages < 1) {
      Raise(Status::Invalid("max_messages must be >= 1, got " + std::to_string(max_messages)));
    }
    max_messages_ = static_cast<std::size_t>(max_messages);
    Reset();
  }

  py::object Push(double t_s, double vx_mps, double vy_mps, double vz_mps) {
    if (service_) {
      listener_.Clear();
      const double v[3] = {vx_mps, vy_mps, vz_mps};
      const std::int64_t reported = listener_.reports();
      if (!service_->PushSample(0, t_s, v, 0.0)) {
        Raise(Status::Input("sample rejected at t = " + FormatNumber(t_s) + " s: " +
                            listener_.LastSince(reported, "dropped") +
                            " (the detector is unchanged)"));
      }
      if (!listener_.has_decision()) return py::none();
      OnlineDecision d = listener_.decision();
      d.joint_threshold = config_.config.imu.joint_threshold;
      return py::cast(d);
    }
    const Detector::PushResult r = detector_->Push(t_s, vx_mps, vy_mps, vz_mps);
    if (r == Detector::PushResult::kRejected) {
      Raise(Status::Input(
          "sample rejected at t = " + FormatNumber(t_s) +
          " s: a non-finite time or a time not after the previous sample "
          "(the detector is unchanged)"));
    }
    if (r != Detector::PushResult::kDecision) return py::none();
    OnlineDecision d;
    d.decision = detector_->decision();
    return py::cast(d);
  }

  void PushImu(double t_s, double ax, double ay, double az, double wx, double wy, double wz) {
    const double f[3] = {ax, ay, az}, w[3] = {wx, wy, wz};
    for (double x : {t_s, ax, ay, az, wx, wy, wz}) {
      if (!std::isfinite(x)) {
        Raise(Status::Input("imu sample at t = " + FormatNumber(t_s) +
                            " s: a value is not finite; dropped"));
      }
    }
    const std::int64_t reported = listener_.reports();
    if (!ImuService()->PushImu(0, t_s, f, w)) {
      Raise(Status::Input(listener_.LastSince(reported, "dropped")));
    }
  }

  void PushAttitude(double t_s, double qw, double qx, double qy, double qz) {
    const double q[4] = {qw, qx, qy, qz};
    for (double x : {t_s, qw, qx, qy, qz}) {
      if (!std::isfinite(x)) {
        Raise(Status::Input("att sample at t = " + FormatNumber(t_s) +
                            " s: a value is not finite; dropped"));
      }
    }
    const std::int64_t reported = listener_.reports();
    if (!ImuService()->PushAttitude(0, t_s, q)) {
      Raise(Status::Input(listener_.LastSince(reported, "dropped")));
    }
  }

  // Forgets every sample: a new detector (or service) from the config.
  void Reset() {
    detector_.reset();
    service_.reset();
    listener_ = LastDecision(max_messages_);
    if (!config_.config.has_imu()) {
      Check(Detector::Create(config_.config, &detector_));
      return;
    }
    // The service reads its detector config from a file: a private
    // temporary copy, removed once it is read.
    const char* tmp = std::getenv("TMPDIR");
    std::string path = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") +
                       "/lostplot_detector_XXXXXX";
    const int fd = mkstemp(path.data());
    if (fd < 0) Raise(Status::Output("cannot create a temporary file like " + path));
    close(fd);
    Status status = SaveDetectorConfig(path, config_.config);
    if (status.ok()) {
      service::ServiceConfig config;
      service::EstimatorSpec spec;
      spec.name = "python";
      spec.config_path = path;
      spec.stale_timeout_s = 3600.0;  // Never checked: Tick is not called.
      config.estimators.push_back(spec);
      // Tick, which resets the per-second limit on reports, is not called
      // either: the most the config allows, so that each refused sample
      // says why (the listener keeps only the last max_messages).
      config.max_errors_per_s = 1000000;
      status = service::Service::Create(config, {}, &listener_, 0.0, &service_);
    }
    std::remove(path.c_str());
    Check(status);
  }

  const Config& config() const { return config_; }
  bool imu_on() const { return service_ != nullptr; }
  std::vector<std::string> messages() const {
    return {listener_.messages().begin(), listener_.messages().end()};
  }
  std::int64_t messages_dropped() const { return listener_.dropped(); }
  std::vector<std::string> TakeMessages() { return listener_.Take(); }

 private:
  service::Service* ImuService() {
    if (!service_) {
      Raise(Status::Config("the config has no imu block: the online detector is velocity "
                           "only (calibrate on logs with IMU and attitude for the channel)"));
    }
    return service_.get();
  }

  Config config_;
  std::size_t max_messages_ = 1000;
  std::unique_ptr<Detector> detector_;
  LastDecision listener_;
  std::unique_ptr<service::Service> service_;
};

// lostplot evaluate: the JSON text that --json writes. `healthy` (None or a
// list of Streams) feeds the baselines; None takes the config's calibration
// inputs by path, read as the CLI reads them.
std::string Evaluate(const std::vector<Stream>& inputs, const Config& c,
                     bool baselines, const std::vector<double>& sweep_hz,
                     const py::object& healthy, const std::string& config_name,
                     const std::string& topic, const std::string& frame) {
  evaluation::EvaluationRequest request;
  request.config_name = config_name;
  for (const Stream& s : inputs) request.inputs.push_back(NameOf(s));
  request.load_input = [&inputs](std::size_t i, const std::string&,
                                 std::shared_ptr<const VelocityStream>* stream) {
    *stream = inputs[i].stream;
    return Status::Ok();
  };
  request.sweep_hz = sweep_hz;
  request.baselines = baselines;
  std::vector<Stream> healthy_streams;
  if (!healthy.is_none()) healthy_streams = healthy.cast<std::vector<Stream>>();
  for (const Stream& s : healthy_streams) request.healthy.push_back(NameOf(s));
  // The config's own inputs are read with the same selection as the inputs.
  readers::ReadOptions read_options;
  read_options.topic = topic;
  read_options.accept_world_frame = frame == "world";
  request.load_healthy = [&healthy_streams, &read_options](
                             std::size_t i, const std::string& name,
                             std::shared_ptr<const VelocityStream>* stream) {
    if (!healthy_streams.empty()) {
      *stream = healthy_streams[i].stream;
      return Status::Ok();
    }
    auto loaded = std::make_shared<VelocityStream>();
    std::vector<std::string> notes;
    const Status status =
        readers::ReadVelocity(name, read_options, loaded.get(), &notes);
    if (status.ok()) *stream = std::move(loaded);
    return status;
  };
  evaluation::Evaluation result;
  Status status;
  {
    py::gil_scoped_release release;
    status = evaluation::Evaluate(request, c.config, &result);
  }
  Check(status);
  return evaluation::EvaluationJson(result);
}

#ifdef LOSTPLOT_HAVE_SIM
// lostplot simulate: one flight, its stream and its summary.
Stream Simulate(const std::string& scenario_path,
                const std::vector<std::string>& fault_paths, std::uint64_t seed,
                const py::object& duration_s, const py::object& rate_hz) {
  sim::ScenarioConfig scenario;
  Check(sim::LoadScenario(scenario_path, &scenario));
  std::vector<sim::FaultSpec> faults;
  for (const std::string& path : fault_paths) Check(sim::LoadFaults(path, &faults));
  Check(sim::CheckFaultsFit(scenario, faults));
  sim::SimulationOptions options;
  options.seed = seed;
  options.duration_s = duration_s.is_none() ? 0.0 : duration_s.cast<double>();
  options.output_rate_hz = rate_hz.is_none() ? 0.0 : rate_hz.cast<double>();
  if (!duration_s.is_none() && !(options.duration_s > 0.0)) {
    Raise(Status::Invalid("duration must be > 0 s"));
  }
  if (!rate_hz.is_none() && !(options.output_rate_hz > 0.0)) {
    Raise(Status::Invalid("rate must be > 0 Hz"));
  }
  auto result = std::make_shared<sim::SimulationResult>();
  Status status;
  {
    py::gil_scoped_release release;
    status = sim::RunSimulation(scenario, faults, options, result.get());
  }
  Check(status);
  Stream s;
  const sim::RunSummary& r = result->summary;
  s.summary["scenario"] = scenario.name;
  s.summary["seed"] = seed;
  s.summary["outcome"] = sim::RunOutcomeName(r.outcome);
  s.summary["detail"] = r.detail;
  s.summary["end_time_s"] = r.end_time_s;
  s.summary["samples"] = r.samples;
  s.summary["velocity_rmse_mps"] = r.velocity_rmse_mps;
  s.summary["label_windows"] = r.label_windows;
  s.summary["faulty_windows"] = r.faulty_windows;
  s.summary["velocity_nees_mean"] = r.velocity_nees_mean;
  s.summary["state_nees_mean"] = r.state_nees_mean;
  s.summary["updates_accepted"] = r.updates_accepted;
  s.summary["updates_rejected"] = r.updates_rejected;
  s.summary["mujoco_warnings"] = r.mujoco_warnings;
  // The stream lives as long as the result that holds it.
  s.stream = std::shared_ptr<const VelocityStream>(result, &result->stream);
  return s;
}
#endif

}  // namespace
}  // namespace lostplot::python

PYBIND11_MODULE(_lostplot, m) {
  using namespace lostplot;
  using namespace lostplot::python;
  m.doc() = "The C++ engine of lostplot (use the `lostplot` package).";

  // Exceptions: one class per exit-code class of the CLI.
  Exceptions& e = Errors();
  // Each class derives from lostplot.Error and, where one fits, from the
  // built-in exception Python code already catches (ValueError, OSError).
  auto make = [&m](const char* name, PyObject* base, PyObject* builtin,
                   int exit_code, const char* doc) {
    PyObject* bases = builtin ? PyTuple_Pack(2, base, builtin) : PyTuple_Pack(1, base);
    PyObject* type = PyErr_NewExceptionWithDoc(
        (std::string("lostplot.") + name).c_str(), doc, bases, nullptr);
    Py_DECREF(bases);
    py::object handle = py::reinterpret_borrow<py::object>(type);
    handle.attr("exit_code") = exit_code;
    m.attr(name) = handle;
    return type;
  };
  e.error = make("Error", PyExc_Exception, nullptr, 1,
                 "A lostplot failure; the message is the CLI's. Subclasses "
                 "carry the CLI's exit code as `exit_code`.");
  e.usage = make("UsageError", e.error, PyExc_ValueError, 2,
                 "A parameter out of range (the CLI's exit code 2).");
  e.input = make("InputError", e.error, nullptr, 3,
                 "An input log or stream is unreadable or malformed; the "
                 "message names the file, line or offset, column and value "
                 "(exit code 3).");
  e.config = make("ConfigError", e.error, nullptr, 4,
                  "A configuration (detector config, scenario, fault file) is "
                  "malformed or does not fit the input (exit code 4).");
  e.output = make("OutputError", e.error, PyExc_OSError, 5,
                  "An output file could not be written (exit code 5).");
  e.unavailable = make("UnavailableError", e.error, nullptr, 6,
                       "A feature this build lacks (exit code 6).");

  py::class_<Stream>(m, "Stream")
      .def(py::init(&StreamFromArrays), py::arg("t"), py::arg("v"),
           py::arg("label") = py::none(), py::arg("columns") = py::none(),
           py::arg("source") = "<arrays>")
      .def_property_readonly("t", [](py::object self) {
        return View(self.cast<const Stream&>().stream->t_s, self);
      })
      .def_property_readonly("vx", [](py::object self) {
        return View(self.cast<const Stream&>().stream->vx_mps, self);
      })
      .def_property_readonly("vy", [](py::object self) {
        return View(self.cast<const Stream&>().stream->vy_mps, self);
      })
      .def_property_readonly("vz", [](py::object self) {
        return View(self.cast<const Stream&>().stream->vz_mps, self);
      })
      .def_property_readonly("v", [](const Stream& s) {
        const VelocityStream& st = *s.stream;
        return Stacked({&st.vx_mps, &st.vy_mps, &st.vz_mps});
      })
      .def_property_readonly("label", [](py::object self) -> py::object {
        const Stream& s = self.cast<const Stream&>();
        if (!s.stream->has_label()) return py::none();
        return View(s.stream->label, self);
      })
      .def_property_readonly("columns", [](py::object self) {
        const VelocityStream& st = *self.cast<const Stream&>().stream;
        py::dict d;
        if (st.has_truth()) {
          d["vx_true"] = View(st.vx_true_mps, self);
          d["vy_true"] = View(st.vy_true_mps, self);
          d["vz_true"] = View(st.vz_true_mps, self);
        }
        for (std::size_t k = 0; k < st.extra_names.size(); ++k) {
          d[py::str(st.extra_names[k])] = View(st.extra_columns[k], self);
        }
        return d;
      })
      .def_property_readonly("fault", [](const Stream& s) -> py::object {
        if (!s.stream->has_fault()) return py::none();
        return py::cast(s.stream->fault);
      })
      .def_property_readonly("source", [](const Stream& s) { return s.stream->source; })
      .def_property_readonly("path", [](const Stream& s) { return s.path; })
      .def_property_readonly("notes", [](const Stream& s) { return s.notes; })
      .def_property_readonly("comments", [](const Stream& s) { return s.stream->comments; })
      .def_property_readonly("summary", [](const Stream& s) { return s.summary; })
      .def_property_readonly("rate_hz", [](const Stream& s) {
        return cli::ResolveRate(*s.stream, 0.0);
      })
      .def("__len__", [](const Stream& s) { return s.stream->size(); })
      .def("to_csv", [](const Stream& s, const py::object& path_like) {
        // A str or any os.PathLike.
        const std::string path =
            py::str(py::module_::import("os").attr("fspath")(path_like));
        Status status;
        {
          py::gil_scoped_release release;
          status = WriteStreamCsv(path, *s.stream);
        }
        Check(status);
      }, py::arg("path"),
           "Writes the stream CSV with every column to `path` (str or "
           "os.PathLike) atomically; OutputError when it cannot.")
      .def("to_csv_text", [](const Stream& s) { return FormatStreamCsv(*s.stream); },
           "The stream CSV text that to_csv writes.");

  py::class_<Config>(m, "Config")
      .def_static("load", &LoadConfig, py::arg("path"))
      .def_static("from_yaml", &ParseConfig, py::arg("text"),
                  py::arg("source") = "<string>")
      .def("save", [](const Config& c, const std::string& path) {
        Check(SaveDetectorConfig(path, c.config));
      }, py::arg("path"))
      .def("to_yaml", [](const Config& c) { return FormatDetectorConfig(c.config); })
      .def_property_readonly("bins", [](const Config& c) { return BinsDict(c.config); })
      .def_property_readonly("threshold", [](const Config& c) { return c.config.threshold_m2_s2; })
      .def_property_readonly("name", [](const Config& c) { return c.config.estimator; })
      .def_property_readonly("sample_rate_hz", [](const Config& c) { return c.config.signal.sample_rate_hz; })
      .def_property_readonly("window_s", [](const Config& c) { return c.config.signal.window_s; })
      .def_property_readonly("hop_s", [](const Config& c) { return c.config.signal.hop_s; })
      .def_property_readonly("fp_rate", [](const Config& c) { return c.config.fp_rate; })
      .def_property_readonly("bin_width_mps", [](const Config& c) { return c.config.bin_width_mps; })
      .def_property_readonly("cutoff_rule", [](const Config& c) {
        return std::string(CutoffRuleName(c.config.cutoff.rule));
      })
      .def_property_readonly("threshold_rule", [](const Config& c) {
        return std::string(ThresholdRuleName(c.config.threshold_rule));
      })
      .def_property_readonly("inputs", [](const Config& c) {
        py::list inputs;
        for (const InputProvenance& p : c.config.provenance.inputs) {
          py::dict d;
          d["path"] = p.path;
          d["sha256"] = p.sha256;
          d["samples"] = p.samples;
          d["windows"] = p.windows;
          d["healthy_windows"] = p.healthy_windows;
          d["excluded_faulty_windows"] = p.excluded_faulty_windows;
          d["held_out_flagged_fraction"] = p.held_out_flagged_fraction;
          inputs.append(d);
        }
        return inputs;
      })
      .def_readonly("summary", &Config::summary);

  // The IMU channel's fields of a decision: None with the channel off.
  auto imu_field = [](double BlackBoxDecision::*field) {
    return [field](const OnlineDecision& d) -> py::object {
      if (!d.imu_on) return py::none();
      return py::float_(d.joint.*field);
    };
  };
  py::class_<OnlineDecision>(m, "Decision",
                       "One decision of the online detector: t_end (s, the "
                       "newest sample), speed_mps (mean |v| of the window, "
                       "m/s), bin, cutoff_hz (Hz), score and threshold "
                       "((m/s)^2, the velocity channel's), window_flagged "
                       "(score > threshold), flagged (the velocity channel "
                       "after k-of-n debouncing; with the IMU channel on, the "
                       "black box's joint decision), status ('ok', 'warm-up', "
                       "'dropout', 'extrapolated') and scored. With the IMU "
                       "channel on, as detect's CSV columns of the window: "
                       "imu_score ((m/s^2)^2), imu_ratio and velocity_ratio "
                       "(each channel's score over its threshold), combined "
                       "(-log10 of the joint healthy tail probability of the "
                       "two ratios, decades), joint_threshold (decades; "
                       "flagged is combined > joint_threshold), "
                       "velocity_flagged (the velocity channel alone) and "
                       "imu_flagged (imu_ratio > 1); with it off they are "
                       "None but velocity_flagged, which is flagged. "
                       "Unscored decisions have NaN numbers and bin -1.")
      .def_property_readonly("t_end", [](const OnlineDecision& d) { return d.decision.t_end_s; })
      .def_property_readonly("speed_mps", [](const OnlineDecision& d) { return d.decision.speed_mps; })
      .def_property_readonly("bin", [](const OnlineDecision& d) { return d.decision.bin; })
      .def_property_readonly("cutoff_hz", [](const OnlineDecision& d) { return d.decision.cutoff_hz; })
      .def_property_readonly("score", [](const OnlineDecision& d) { return d.decision.score_m2_s2; })
      .def_property_readonly("threshold",
                             [](const OnlineDecision& d) { return d.decision.threshold_m2_s2; })
      .def_property_readonly("window_flagged",
                             [](const OnlineDecision& d) { return d.decision.window_flagged; })
      .def_property_readonly("flagged", [](const OnlineDecision& d) { return d.decision.flagged; })
      .def_property_readonly("scored", [](const OnlineDecision& d) { return d.decision.scored(); })
      .def_property_readonly("status", [](const OnlineDecision& d) {
        return std::string(DecisionStatusName(d.decision.status));
      })
      .def_property_readonly("imu_score", imu_field(&BlackBoxDecision::imu_score_m2_s4))
      .def_property_readonly("imu_ratio", imu_field(&BlackBoxDecision::imu_ratio))
      .def_property_readonly("velocity_ratio", imu_field(&BlackBoxDecision::velocity_ratio))
      .def_property_readonly("combined", imu_field(&BlackBoxDecision::combined))
      .def_property_readonly("joint_threshold", [](const OnlineDecision& d) -> py::object {
        if (!d.imu_on) return py::none();
        return py::float_(d.joint_threshold);
      })
      .def_property_readonly("velocity_flagged", [](const OnlineDecision& d) {
        return d.imu_on ? d.joint.velocity.flagged : d.decision.flagged;
      })
      .def_property_readonly("imu_flagged", [](const OnlineDecision& d) -> py::object {
        if (!d.imu_on) return py::none();
        return py::bool_(d.joint.imu_ratio > 1.0);
      })
      .def("__repr__", [](const OnlineDecision& o) {
        const Decision& d = o.decision;
        std::string text = "Decision(t_end=" + FormatNumber(d.t_end_s) + ", status='" +
                           DecisionStatusName(d.status) + "', score=" +
                           FormatNumber(d.score_m2_s2) + ", threshold=" +
                           FormatNumber(d.threshold_m2_s2);
        if (o.imu_on) {
          text += ", imu_ratio=" + FormatNumber(o.joint.imu_ratio) +
                  ", velocity_ratio=" + FormatNumber(o.joint.velocity_ratio) +
                  ", combined=" + FormatNumber(o.joint.combined);
        }
        return text + ", flagged=" + (d.flagged ? "True" : "False") + ")";
      });

  py::class_<PyDetector>(m, "Detector")
      .def(py::init<const Config&, std::int64_t>(), py::arg("config"),
           py::arg("max_messages") = 1000)
      .def("push", &PyDetector::Push, py::arg("t"), py::arg("vx"), py::arg("vy"),
           py::arg("vz"))
      .def("push_imu", &PyDetector::PushImu, py::arg("t"), py::arg("ax"), py::arg("ay"),
           py::arg("az"), py::arg("wx"), py::arg("wy"), py::arg("wz"))
      .def("push_attitude", &PyDetector::PushAttitude, py::arg("t"), py::arg("qw"),
           py::arg("qx"), py::arg("qy"), py::arg("qz"))
      .def("reset", &PyDetector::Reset)
      .def_property_readonly("imu_on", &PyDetector::imu_on)
      .def_property_readonly("messages", &PyDetector::messages)
      .def_property_readonly("messages_dropped", &PyDetector::messages_dropped)
      .def("take_messages", &PyDetector::TakeMessages)
      .def_property_readonly("config", &PyDetector::config);

  m.def("read", &Read, py::arg("path"), py::arg("topic") = "",
        py::arg("instance") = -1, py::arg("from_poses") = false,
        py::arg("frame") = "", py::arg("imu_topic") = "");
  m.def("psd", &Psd, py::arg("stream"), py::arg("rate") = py::none(),
        py::arg("nperseg") = 0, py::arg("window_s") = 1.0);
  m.def("windows", &Windows, py::arg("stream"), py::arg("bands"),
        py::arg("tail_hz"), py::arg("rate") = py::none(), py::arg("nperseg") = 0,
        py::arg("window_s") = 1.0, py::arg("hop_s") = 0.1);
  m.def("calibrate", &Calibrate);
  m.def("detect", &Detect, py::arg("stream"), py::arg("config"),
        py::arg("imu_latency") = py::none());
  m.def("evaluate", &Evaluate);
#ifdef LOSTPLOT_HAVE_SIM
  m.def("simulate", &Simulate, py::arg("scenario"), py::arg("faults"),
        py::arg("seed"), py::arg("duration") = py::none(),
        py::arg("rate") = py::none());
#endif
  m.attr("__version__") = LOSTPLOT_VERSION;
}
