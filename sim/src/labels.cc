#include "lostplot/sim/labels.h"

#include <cmath>
#include <vector>

namespace lostplot::sim {

LabelCounts LabelStream(VelocityStream* stream, const LabelOptions& options) {
  // Tiles of the simulation clock: floor(t / window_s).
  LabelGrid grid;
  grid.window_s = options.window_s;
  LabelCounts counts;
  std::vector<int8_t> labels;
  // The simulator's own streams always have truth and valid default options.
  if (RowLabels(*stream, options, grid, &labels, &counts).ok()) {
    stream->label = std::move(labels);
  }
  return counts;
}

double VelocityRmse(const VelocityStream& stream) {
  if (stream.size() == 0) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const double e = VelocityErrorMps(stream, i);
    sum += e * e;
  }
  return std::sqrt(sum / stream.size());
}

}  // namespace lostplot::sim
