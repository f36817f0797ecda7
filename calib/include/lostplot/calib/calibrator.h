// The calibrator: healthy windows in, a detector config out (METHOD.md,
// "Calibration from healthy data only").
//
// Every input stream is cut into windows by the same WindowAnalyzer the
// detector uses. Windows whose label (the input's label column, else the
// 0.2 m/s truth rule, over the 0.1 s label window ending at t_end) says
// faulty are left out and counted; unknown and unlabelled windows count as
// healthy, since the inputs are meant to be healthy logs.
//
// Per speed bin of bin_width_mps with at least min_bin_windows healthy
// windows, the cut-off follows the rule (relative, absolute or fixed). Bins
// with fewer windows take the fallback: the cut-off of the nearest populated
// bin below (the lowest populated bin for bins below it), or with
// speed_model the fitted curve but never below the nearest populated bin
// below; so the cut-off never decreases into the extrapolated range. Such
// bins are marked extrapolated. The table
// reaches past the fastest healthy window up to table_max_speed_mps.
//
// The threshold is the value that fp_rate of the healthy windows exceed,
// each scored with its own bin's cut-off: the order statistic that exactly
// round(fp_rate n) of the n scores exceed (ties aside), so calibration
// flags fp_rate of its own data within one window. With per_bin_threshold a
// bin with at least min_threshold_windows windows takes its own quantile,
// an extrapolated bin the speed model's value (with speed_model), any other
// bin the pooled value; the per-bin values
// are then scaled by one common factor so that the pooled promise holds
// exactly as well.
//
// Flights pooling (threshold_pooling kFlights). Healthy flights differ in
// their high-frequency floor (on EuRoC the V2 room's floor is 2-3 times the
// V1 room's at equal speed), so a quantile of all windows holds on the
// calibration data but not on a new flight. With flights pooling each input
// is one sample of a population of flights: with r = score / threshold (the
// windows-pooled threshold, or the per-bin ones), l_j = log of input j's own
// (1 - fp_rate) quantile of r, over the J inputs with at least
// min_flight_windows healthy windows. The flight effect l_j has mean mu and
// variance s^2 = var(l_j) (J - 1 dof), of which v = mean of the quantiles'
// own sampling variances (p (1 - p) / n_j (d log Q / dp)^2, with the slope of
// the log-quantile from the quantiles at p +- h) is noise; so the between-
// flight variance is tau^2 = max(0, s^2 - v) (DerSimonian-Laird), and a new
// flight's effect is N(mu, tau^2 (1 + 1 / J)). Each window's z = log r -
// l_j gives the within-flight shape (flights weighted equally). The threshold
// factor x solves E_delta[ sum w_i [z_i > log x - mu - delta] ] = fp_rate,
// the expected exceedance on a new flight, by bisection (delta on a fixed
// grid of 241 normal points over +-6 sd). With alike flights tau = 0 and x is
// the flight-weighted quantile (close to the windows-pooled one); with unlike
// flights the threshold rises, and the calibration data is flagged less than
// fp_rate: the promise moves from the calibration data to the next flight.
// Fewer than two such inputs: windows pooling, said in the summary.
// Calibrate takes r from every input's scores counted on cutoff_grid and
// spread over their buckets (AppendSpreadRatios), as the mergeable
// statistics do, so both give the same pooled threshold times the factor.
//
// Next-flight pooling (kNextFlight, the default): the threshold factor is
// the larger of the flights pooling factor above and the largest of the
// flights' own (1 - fp_rate) quantiles of r, so that every calibration
// flight respects the threshold and a new flight from their population is
// expected to exceed it at most fp_rate of the time. Fewer than two flights:
// windows pooling, said in the summary (NextFlightFactor).
//
// The detectable cut-off (CutoffRule::kDetectable, the default): one f_co
// for every bin, the f_k where added noise is most detectable under the next-flight
// threshold (least worst regret over the flights, else the envelope rule: see
// calib/DETECTABLE.md and ChooseDetectableCutoff).
//
// The held-out check (held_out_check, two or more inputs): for each input j,
// the calibration (cut-offs and threshold, same options) on the other inputs
// alone, and the fraction of j's healthy windows it flags; recorded in the
// provenance. It is what a new flight like j would see, measured. Up to
// kHeldOutFolds inputs each is left out alone; with more, input j is left
// out with the others of its fold (j mod kHeldOutFolds), so the check costs
// at most kHeldOutFolds calibrations of the table; each flight's statistics
// of the detectable cut-off are computed once for all of them
// (reuse_flight_statistics).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "lostplot/detector/labels.h"
#include "lostplot/detector/detector_config.h"
#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"
#include "lostplot/detector/window_analyzer.h"

namespace lostplot::calib {

// The windows of one or more streams with their PSDs, labels and sources.
struct WindowTable {
  double sample_rate_hz = 0.0;
  int bins = 0;               // PSD bins per window.
  double bin_width_hz = 0.0;  // df = fs / L.
  std::vector<double> t_end_s, speed_mps, total_power_m2_s2;
  std::vector<int8_t> label;  // Of the label window ending at t_end.
  std::vector<int> input;     // Index of the stream the window came from.
  std::vector<double> psd;    // size() x bins, (m/s)^2/Hz.

  std::size_t size() const { return t_end_s.size(); }
  const double* Psd(std::size_t window) const {
    return psd.data() + window * static_cast<std::size_t>(bins);
  }
};

// Analyzes `stream` and appends its windows to `table`, labelled with
// `label_options` (see WindowLabeler). The first call sets the table's
// geometry; later calls must use the same analyzer options. The first call
// also reserves room for `reserve_windows` windows (0: none), so that a
// caller who knows how many windows all its streams give at most (a
// stream's size / hop samples + 1 each) has the table copied as it grows
// never (in Calibrate, 48 MB for ten 10-minute 200 Hz flights).
Status AppendWindows(const VelocityStream& stream,
                     const AnalyzerOptions& analyzer_options,
                     const LabelOptions& label_options, int input_index,
                     WindowTable* table, std::size_t reserve_windows = 0);

// The cut-off of one bin from the windows `rows` of `table` by `spec`
// (relative or absolute; fixed returns spec.fixed_hz): the lowest f_k whose
// median tail power T(f_k) = P over [f_k, fs/2] satisfies the rule, or fs/2
// when none does. `rows` must not be empty.
double BinCutoffHz(const WindowTable& table,
                   const std::vector<std::size_t>& rows,
                   const CutoffSpec& spec);

// The threshold that exactly round(fp_rate n) of `scores` exceed (strictly),
// ties aside: the (n - m)-th smallest score. 0 for no score.
double ExceedanceThreshold(std::vector<double> scores, double fp_rate);

// The 0-based index, among n >= 1 sorted scores, that ExceedanceThreshold
// takes: n - m - 1 with m = min(round(fp_rate n), n - 1).
std::int64_t ExceedanceIndex(std::int64_t n, double fp_rate);

// The index k of the first PSD bin at or above `hz` (as BandPower includes
// bins f_k >= f1, up to 1e-9 bin widths), clamped to [0, bins - 1].
int FirstBinAtOrAbove(double hz, double df_hz, int bins);

// METHOD.md's fallback for the bins of `bins` with fewer than
// min_bin_windows healthy windows (the others hold measured cut-offs; at
// least one must): the nearest populated bin below, the lowest populated bin
// for bins below it, the fixed cut-off for the fixed rule, or with
// `speed_model` (not for the fixed rule) its curve snapped up to the PSD grid
// of `psd_bins` bins of `df_hz` but never below the nearest populated bin
// below. Marks them extrapolated with their source. Used by LearnCutoffs and
// by the mergeable statistics alike.
void FillSparseBins(const CutoffSpec& cutoff, std::int64_t min_bin_windows,
                    double nyquist_hz, double df_hz, int psd_bins,
                    const MonotoneCurve* speed_model, double bin_width_mps,
                    std::vector<SpeedBin>* bins);

inline constexpr int kHeldOutFolds = 10;

// The disturbance families the detectable cut-off is chosen for: an added
// velocity disturbance whose one-sided PSD (sum of the three axes) is
// level * shape(f), (m/s)^2/Hz.
enum class Disturbance : std::uint8_t {
  kWhite,  // Broadband velocity noise: shape 1.
  kJumps,  // Sparse velocity jumps (steps) or a random walk: shape 1 / f^2.
};
inline constexpr int kDisturbances = 2;

// The power a disturbance of unit level adds to the tail score from PSD bin
// k of a `bins`-bin Welch PSD (bin width df_hz): the expected estimate of
// its shape summed over bins k .. bins - 1 times df, with the half weight
// of a Nyquist bin; fs/2 - f_k + df/2 for white noise, about 1/f - 2/fs for
// jumps (Hz and 1/Hz). 1 <= k and f_k = k df < nyquist_hz, else 0.
double DisturbanceTailPower(Disturbance disturbance, int k, double df_hz,
                            int bins, double nyquist_hz);

// A log-spaced grid of tail powers, (m/s)^2: bins_per_decade buckets per
// decade over [min_m2_s2, max_m2_s2), bucket 0 for values below the range
// (0 included) and one overflow bucket. The mergeable statistics
// (calibration_stats.h) count tail powers in it; the detectable cut-off
// reads its tail statistics at its resolution (LogGrid::Read), in
// `calibrate` and in the statistics alike, so that both choose the same
// cut-off from the same windows (calib/DETECTABLE.md).
struct LogGridSpec {
  double min_m2_s2 = 1e-12;
  double max_m2_s2 = 1e3;
  int bins_per_decade = 100;
  bool operator==(const LogGridSpec& o) const {
    return min_m2_s2 == o.min_m2_s2 && max_m2_s2 == o.max_m2_s2 &&
           bins_per_decade == o.bins_per_decade;
  }
};

// The buckets of a LogGridSpec (0 < min < max, bins_per_decade >= 1; the
// caller validates).
class LogGrid {
 public:
  explicit LogGrid(const LogGridSpec& spec);
  // Buckets, under- and overflow included.
  int buckets() const { return buckets_; }
  // The bucket of a value: 0 = underflow (NaN too), buckets() - 1 = overflow.
  int BucketOf(double value_m2_s2) const noexcept;
  // The geometric middle of a bucket (the lower range end for the underflow
  // and the upper end for the overflow bucket).
  double BucketValue(int bucket) const noexcept;
  // What a histogram of this grid returns for an order statistic equal to
  // `value_m2_s2`: 0 in the underflow bucket, else its bucket's value.
  // Within a factor sqrt(10^(1 / bins_per_decade)) of the value inside the
  // range; monotone, so an order statistic of read values is the read
  // order statistic.
  double Read(double value_m2_s2) const noexcept;
  // The i-th (0-based) of `count` values of a bucket spread evenly in log
  // over it (its geometric middle for one; 0 in the underflow and the upper
  // range end in the overflow bucket): a histogram's windows as the
  // flights-pooling factor takes them, in `calibrate` and the statistics
  // alike (AppendSpreadRatios).
  double Spread(int bucket, std::int64_t i, std::int64_t count) const noexcept;

 private:
  LogGridSpec spec_;
  int buckets_ = 0;
  double log10_min_ = 0.0;
};

// What ChooseDetectableCutoff found.
struct DetectableCutoff {
  // The chosen PSD bin k (f_co = k df), -1 when no candidate holds power.
  int bin = -1;
  // Per disturbance at the chosen bin: the smallest level whose added
  // power lifts the median window's tail power to the threshold, d =
  // (T(f) - m(f)) / G(f); ((m/s)^2/Hz for white noise).
  double level[kDisturbances] = {0.0, 0.0};
  // The chosen bin's regret (>= 1: the worst over disturbances of its level
  // over that disturbance's best level at any candidate), and the smallest
  // regret of any other candidate (infinity when none).
  double regret = 0.0;
  double runner_up_regret = 0.0;
  // With a relative error e of T and m (histogram estimates): true when
  // another candidate's regret could be below the chosen one's once every
  // T and m may be off by a factor (1 + e) either way.
  bool marginal = false;
  // Which rule chose: true for the per-flight minimax regret (the default
  // with two or more flights), false for the envelope rule (the previous
  // default: one member, the envelope of the flights' quantiles against the
  // pooled median). With per_flight, regret and runner_up_regret are the
  // worst flight's regret, and `flights` the flights that took part.
  bool per_flight = false;
  int flights = 0;
  // Flights left out of the per-flight minimax because their least level
  // is 0 (their own quantile equals their median at some candidate: a
  // constant or quantised tail there, where no regret is defined).
  int degenerate_flights = 0;
};

// The detectable cut-off from, per PSD bin k = 0 .. n - 1 (n >= 3), the
// threshold T(f_k) a healthy window's tail power T(f_k) would be compared
// with and the median m(f_k) of the healthy tail powers: the candidate k in
// [1, n - 1] with 0 < f_k < fs/2 and T(f_k) > 0 that minimises the regret
// max over the disturbances `chosen_for` of d(k) / min_k' d(k'), d as in
// DetectableCutoff (levels are reported for every disturbance). The default
// is white noise alone: with jumps in the minimax the cut-off fell into the
// motion band and lost PR-AUC (calib/DETECTABLE.md). Deterministic (ties:
// the lowest k). Works for any score that is a tail power of a PSD (a
// second signal calibrates with it too).
//
// With flight_quantile and flight_median (one vector of n per calibration
// flight: the flight's own (1 - fp_rate) quantile Q_j(f_k) and median
// m_j(f_k) of its tail powers) and at least two flights whose least level
// is above 0: the per-flight minimax regret instead (the default, see
// calib/DETECTABLE.md), over the same candidates: d_j(k) = max(0, Q_j - m_j)
// / G(k) for white noise, regret_j(k) = d_j(k) / min_k' d_j(k'), and the k
// minimising max_j regret_j(k) (ties: the lowest k). A flight whose least
// level is 0 is left out (counted in degenerate_flights); with fewer than
// two flights left, the envelope rule above. The levels reported are the
// envelope's (T against m) at the chosen bin either way.
DetectableCutoff ChooseDetectableCutoff(
    const std::vector<double>& threshold, const std::vector<double>& median,
    double df_hz, double nyquist_hz,
    const std::vector<Disturbance>& chosen_for = {Disturbance::kWhite},
    double relative_error = 0.0,
    const std::vector<std::vector<double>>& flight_quantile = {},
    const std::vector<std::vector<double>>& flight_median = {});

// Per PSD bin k of `table`, over the windows `rows`: the median tail power
// m(f_k) and the threshold proxy of the next-flight rule, the largest of the
// own (1 - fp_rate) quantiles (ExceedanceThreshold) of the flights (inputs)
// with at least min_flight_windows rows, or with fewer than two such flights
// the quantile of all rows. Sets *flights to the flights used (0 when the
// quantile of all rows was taken). With `grid`, every window's tail power
// is read at the grid's resolution first (LogGrid::Read), as the
// statistics' histograms hold it. With flight_quantile_m2_s2 and
// flight_median_m2_s2, also every used flight's own quantile and median per
// bin (empty when the quantile of all rows was taken), for the per-flight
// rule of ChooseDetectableCutoff.
void TailStatistics(const WindowTable& table,
                    const std::vector<std::size_t>& rows, double fp_rate,
                    std::int64_t min_flight_windows,
                    std::vector<double>* threshold_m2_s2,
                    std::vector<double>* median_m2_s2, int* flights,
                    const LogGrid* grid = nullptr,
                    std::vector<std::vector<double>>* flight_quantile_m2_s2 = nullptr,
                    std::vector<std::vector<double>>* flight_median_m2_s2 = nullptr);

struct CalibratorOptions {
  // The estimator's name, recorded in the config.
  std::string estimator;
  // The window geometry (SignalOptions). A sample rate of 0 takes the
  // first input's NominalRateHz (its median rate, rounded to an integer
  // when within 0.01 % of one); every input must be within 1 % of the rate.
  // Segment length 0 is N/2.
  SignalOptions signal;
  // Speed bin width, m/s. Range (0, 100].
  double bin_width_mps = 0.1;
  // The cut-off rule; the detectable shared cut-off by default.
  CutoffSpec cutoff = DefaultCutoff();
  // The resolution at which the detectable cut-off reads its tail
  // statistics (TailStatistics' grid): the statistics' default histogram, so
  // that `calibrate`, `merge` and the service choose the same cut-off.
  LogGridSpec cutoff_grid;
  // Healthy fraction meant to be flagged. Range (0, 0.5].
  double fp_rate = 0.015;
  bool per_bin_threshold = false;
  ThresholdPooling threshold_pooling = ThresholdPooling::kNextFlight;
  // Fewest healthy windows for an input to count as a flight in flights
  // pooling. Range [1, 1e9].
  std::int64_t min_flight_windows = 200;
  // Leave each input out once and measure what the rest flags of it.
  bool held_out_check = true;
  // Compute every flight's statistics of the detectable cut-off (its tail
  // histograms on cutoff_grid, its own Q_j and m_j) once and let the
  // calibration and each held-out fold take the flights they keep, instead
  // of recomputing them per fold. The results are the same to the bit
  // either way (a test compares them); false is the reference.
  bool reuse_flight_statistics = true;
  // Fewest healthy windows for a bin to set its own cut-off. Range [1, 1e9].
  std::int64_t min_bin_windows = 20;
  // Fewest healthy windows for a bin's own threshold (per-bin). [1, 1e9].
  std::int64_t min_threshold_windows = 200;
  // Fit the monotone speed model (Ceres) and use it for sparse bins.
  bool speed_model = false;
  // Beyond the calibrated speeds, scale each extrapolated bin's threshold by
  // the square of its speed over the calibrated top speed
  // (ScaleThresholdsBeyondCalibratedSpeeds); false keeps the paper's one
  // threshold there.
  bool scale_beyond_calibrated_speeds = true;
  // The table covers at least [0, this) m/s. Range [0, 1000].
  double table_max_speed_mps = 5.0;
  LabelOptions labels;
  // Tool version and creation time for the provenance.
  std::string tool_version;
  std::string created_utc;

  Status Validate() const;
  static CutoffSpec DefaultCutoff() {
    CutoffSpec spec;
    spec.rule = CutoffRule::kDetectable;
    return spec;
  }
};

// One calibration input: the stream (not owned; must outlive the call), the
// path it was read from and its SHA-256 for the provenance.
struct CalibrationInput {
  const VelocityStream* stream = nullptr;
  std::string path;
  std::string sha256;
};

// What calibration did, for the summary table.
struct CalibrationSummary {
  std::int64_t windows = 0;
  std::int64_t healthy_windows = 0;
  std::int64_t excluded_faulty_windows = 0;
  std::int64_t flagged_healthy_windows = 0;
  double calibration_flagged_fraction = 0.0;
  // Populated bins, and the highest bin with a healthy window.
  int populated_bins = 0;
  int highest_healthy_bin = -1;
  // The common factor applied to per-bin thresholds (1 when pooled).
  double per_bin_scale = 1.0;
  // Flights pooling: whether it was applied (else the reason it was not),
  // the flights used, and the spread and factor (as in the config).
  bool flights_pooled = false;
  std::string flights_note;
  // The detectable cut-off (kDetectable only): what it chose, and the
  // flights its threshold proxy used (0: the quantile of all windows).
  DetectableCutoff detectable;
  int detectable_flights = 0;
  // The held-out check: inputs measured, the mean of their fractions and
  // their standard deviation and largest value (NaN when none was measured).
  int held_out_inputs = 0;
  int held_out_folds = 0;  // Calibrations made (inputs left out one by one
                           // when equal to the inputs).
  double held_out_mean_fraction = std::numeric_limits<double>::quiet_NaN();
  double held_out_sd_fraction = std::numeric_limits<double>::quiet_NaN();
  double held_out_max_fraction = std::numeric_limits<double>::quiet_NaN();
};

// Learns a config from `inputs`. Fails when an input's rate differs from the
// others', or when no bin has min_bin_windows healthy windows.
Status Calibrate(const std::vector<CalibrationInput>& inputs,
                 const CalibratorOptions& options, DetectorConfig* config,
                 CalibrationSummary* summary);

// The per-bin cut-off table of `config` (bins, and the cut-off speed model
// when options.speed_model) from the `healthy` rows of `table`, with the
// fallback for sparse bins. Used by Calibrate, and by evaluation to apply a
// label-free rule to the healthy windows of labelled data.
Status LearnCutoffs(const WindowTable& table,
                    const std::vector<std::size_t>& healthy,
                    const CalibratorOptions& options, DetectorConfig* config,
                    CalibrationSummary* summary);

// The thresholds of `config` (global, per-bin, the threshold speed model,
// flights pooling) from the `healthy` rows of `table`, once LearnCutoffs has
// set the bins; sets the summary's flagged counts. Used by Calibrate and by
// its held-out check.
Status LearnThresholds(const WindowTable& table,
                       const std::vector<std::size_t>& healthy,
                       const CalibratorOptions& options, DetectorConfig* config,
                       CalibrationSummary* summary);

// The flights-pooling factor (see the file comment) for `ratios` (score /
// threshold of healthy windows) grouped by `flight` (any integer ids):
// sets *factor, *flights (used) and *spread_log; returns false (and leaves
// them) when fewer than two flights have min_flight_windows ratios.
bool FlightPoolingFactor(const std::vector<double>& ratios,
                         const std::vector<int>& flight, double fp_rate,
                         std::int64_t min_flight_windows, double* factor,
                         std::int64_t* flights, double* spread_log);

// Appends the windows of one flight's histogram on `grid` (counts[q]
// windows in bucket q, grid.buckets() counts) to `ratios` as their spread
// values (LogGrid::Spread) over `unit` (> 0; for unit 0 a positive value
// gives +inf, 0 gives 0), each with id `flight` in `flights`. The
// flights-pooling factor of `calibrate` and of the statistics is
// FlightPoolingFactor on these ratios, so both compute it from the same
// values (calib/DETECTABLE.md).
void AppendSpreadRatios(const LogGrid& grid, const std::int64_t* counts, double unit, int flight,
                        std::vector<double>* ratios, std::vector<int>* flights);

// The largest of the flights' own (1 - fp_rate) quantiles of `ratios`
// grouped by `flight`, over the flights with min_flight_windows ratios (0
// when none): the envelope of the next-flight threshold.
double FlightEnvelope(const std::vector<double>& ratios, const std::vector<int>& flight,
                      double fp_rate, std::int64_t min_flight_windows);

// The next-flight factor (kNextFlight, see the file comment) for `ratios`
// grouped by `flight`: the larger of FlightPoolingFactor's and of the
// flights' own (1 - fp_rate) quantiles of the ratios. Returns false (and
// leaves the outputs) with fewer than two flights of min_flight_windows.
// Usable for any score: a second signal's ratios calibrate with it too.
bool NextFlightFactor(const std::vector<double>& ratios,
                      const std::vector<int>& flight, double fp_rate,
                      std::int64_t min_flight_windows, double* factor,
                      std::int64_t* flights, double* spread_log);

// Beyond the calibrated speeds no healthy window says how loud a healthy
// window is, and the tail power of a manoeuvre flown faster grows with the
// square of its speed: so every extrapolated bin above a measured one takes
// the threshold of its bin (BinThreshold) times (v_b / v_c)^2, with v_b its
// upper speed edge and v_c the upper edge of the nearest measured bin below
// (capped at 1e12). Bins below every measured bin keep theirs. Used by
// Calibrate and by the statistics' ToConfig alike.
void ScaleThresholdsBeyondCalibratedSpeeds(DetectorConfig* config);

// The score of window `i` of `table` with `config`: the power above its
// bin's cut-off; sets *bin to that bin.
double WindowScore(const WindowTable& table, std::size_t i,
                   const DetectorConfig& config, int* bin);

// Scores every window of `table` with `config` (its bin's cut-off) and writes
// score and per-bin threshold; used by calibration and evaluation alike.
void ScoreWindows(const WindowTable& table, const DetectorConfig& config,
                  std::vector<double>* scores_m2_s2,
                  std::vector<double>* thresholds_m2_s2);

}  // namespace lostplot::calib
