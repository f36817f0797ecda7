#include "lostplot/detector/log_psd.h"

#include <memory>

#include "lostplot/detector/welch.h"

namespace lostplot {

Status ComputeLogPsd(const VelocityStream& stream, double sample_rate_hz,
                     int segment_length, LogPsd* psd) {
  std::unique_ptr<WelchPsd> welch;
  Status status =
      WelchPsd::Create(WelchOptions{sample_rate_hz, segment_length}, &welch);
  if (!status.ok()) return status;
  const WelchGeometry& g = welch->geometry();
  LogPsd out;
  out.dropouts = FindDropouts(stream.t_s, sample_rate_hz);
  out.psd_x.assign(g.bins, 0.0);
  out.psd_y.assign(g.bins, 0.0);
  out.psd_z.assign(g.bins, 0.0);
  // Runs between dropouts: [begin, end).
  std::vector<std::size_t> bounds{0};
  for (const Dropout& d : out.dropouts) bounds.push_back(d.index);
  bounds.push_back(stream.size());
  for (std::size_t r = 0; r + 1 < bounds.size(); ++r) {
    const std::size_t begin = bounds[r], n = bounds[r + 1] - bounds[r];
    const int segments = g.SegmentCount(n);
    if (segments == 0) continue;
    ++out.runs;
    for (int s = 0; s < segments; ++s) {
      const std::size_t at = begin + static_cast<std::size_t>(s) * g.step;
      welch->AccumulateSegment(stream.vx_mps.data() + at, out.psd_x.data());
      welch->AccumulateSegment(stream.vy_mps.data() + at, out.psd_y.data());
      welch->AccumulateSegment(stream.vz_mps.data() + at, out.psd_z.data());
    }
    out.segments += segments;
  }
  if (out.segments == 0) {
    return Status::Input(stream.source + ": no gap-free run holds a whole "
                         "segment of " + std::to_string(segment_length) +
                         " samples (" + std::to_string(stream.size()) +
                         " samples, " + std::to_string(out.dropouts.size()) +
                         " dropouts)");
  }
  out.frequency_hz.resize(g.bins);
  out.psd_sum.resize(g.bins);
  for (int k = 0; k < g.bins; ++k) {
    const double scale = welch->DensityScale(k) / out.segments;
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
