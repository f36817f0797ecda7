#include "lostplot/detector/log_psd.h"

#include <algorithm>
#include <memory>

#include "lostplot/detector/welch.h"

namespace lostplot {

Status ComputeLogPsd(const VelocityStream& stream, double sample_rate_hz,
                     int segment_length, LogPsd* psd) {
  std::unique_ptr<LogPsdBuilder> builder;
  Status status =
      LogPsdBuilder::Create(sample_rate_hz, segment_length, &builder);
  if (!status.ok()) return status;
  builder->Add(stream.t_s.data(), stream.vx_mps.data(), stream.vy_mps.data(),
               stream.vz_mps.data(), stream.size());
  return builder->Finish(stream.source, psd);
}

Status LogPsdBuilder::Create(double sample_rate_hz, int segment_length,
                             std::unique_ptr<LogPsdBuilder>* builder) {
  std::unique_ptr<WelchPsd> welch;
  Status status =
      WelchPsd::Create(WelchOptions{sample_rate_hz, segment_length}, &welch);
  if (!status.ok()) return status;
  std::unique_ptr<LogPsdBuilder> b(new LogPsdBuilder());
  const WelchGeometry& g = welch->geometry();
  b->welch_ = std::move(welch);
  b->max_gap_s_ = 2.5 / sample_rate_hz;  // as FindDropouts
  b->x_.assign(g.segment_length, 0.0);
  b->y_.assign(g.segment_length, 0.0);
  b->z_.assign(g.segment_length, 0.0);
  b->out_.psd_x.assign(g.bins, 0.0);
  b->out_.psd_y.assign(g.bins, 0.0);
  b->out_.psd_z.assign(g.bins, 0.0);
  *builder = std::move(b);
  return Status::Ok();
}

LogPsdBuilder::~LogPsdBuilder() = default;

void LogPsdBuilder::Add(const double* t_s, const double* vx_mps,
                        const double* vy_mps, const double* vz_mps,
                        std::size_t n) {
  const WelchGeometry& g = welch_->geometry();
  const std::size_t length = static_cast<std::size_t>(g.segment_length);
  const std::size_t step = static_cast<std::size_t>(g.step);
  for (std::size_t i = 0; i < n; ++i, ++samples_) {
    // A gap ends the run (METHOD.md); its partial segment is unused.
    if (has_last_ && t_s[i] - last_t_s_ > max_gap_s_) {
      out_.dropouts.push_back({samples_, last_t_s_, t_s[i]});
      fill_ = 0;
      run_segments_ = 0;
    }
    has_last_ = true;
    last_t_s_ = t_s[i];
    x_[fill_] = vx_mps[i];
    y_[fill_] = vy_mps[i];
    z_[fill_] = vz_mps[i];
    if (++fill_ < length) continue;
    // A whole segment: every segment of a run starts `step` after the last.
    welch_->AccumulateSegment(x_.data(), out_.psd_x.data());
    welch_->AccumulateSegment(y_.data(), out_.psd_y.data());
    welch_->AccumulateSegment(z_.data(), out_.psd_z.data());
    ++out_.segments;
    if (run_segments_++ == 0) ++out_.runs;
    for (auto* axis : {&x_, &y_, &z_}) {
      std::copy(axis->begin() + step, axis->end(), axis->begin());
    }
    fill_ = length - step;
  }
}

Status LogPsdBuilder::Finish(const std::string& source, LogPsd* psd) {
  const WelchGeometry& g = welch_->geometry();
  if (out_.segments == 0) {
    return Status::Input(source + ": no gap-free run holds a whole "
                         "segment of " + std::to_string(g.segment_length) +
                         " samples (" + std::to_string(samples_) +
                         " samples, " + std::to_string(out_.dropouts.size()) +
                         " dropouts)");
  }
  LogPsd out = out_;
  out.frequency_hz.resize(g.bins);
  out.psd_sum.resize(g.bins);
  for (int k = 0; k < g.bins; ++k) {
    const double scale = welch_->DensityScale(k) / out.segments;
    out.frequency_hz[k] = g.FrequencyHz(k);
    out.psd_x[k] *= scale;
    out.psd_y[k] *= scale;
    out.psd_z[k] *= scale;
    out.psd_sum[k] = out.psd_x[k] + out.psd_y[k] + out.psd_z[k];
  }
  *psd = std::move(out);
  return Status::Ok();
}

}  // namespace lostplot
