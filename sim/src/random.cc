#include "lostplot/sim/random.h"

#include <cmath>

namespace lostplot::sim {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

std::uint64_t RotateLeft(std::uint64_t x, int k) {
  return (x << k) | (x >> (64 - k));
}

}  // namespace

std::uint64_t SplitMix64(std::uint64_t value) {
  std::uint64_t z = value + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t DeriveSeed(std::uint64_t run_seed, std::string_view stream) {
  std::uint64_t hash = 14695981039346656037ULL;
  for (char c : stream) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ULL;
  }
  return SplitMix64(SplitMix64(run_seed) ^ hash);
}

Rng::Rng(std::uint64_t seed) {
  // Seed the four words with SplitMix64, as xoshiro's authors recommend.
  std::uint64_t x = seed;
  for (std::uint64_t& word : s_) {
    x += 0x9e3779b97f4a7c15ULL;
    word = SplitMix64(x);
  }
}

std::uint64_t Rng::Next() {
  const std::uint64_t result = RotateLeft(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = RotateLeft(s_[3], 45);
  return result;
}

double Rng::Uniform() { return (Next() >> 11) * 0x1.0p-53; }

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Box-Muller on (0, 1] x [0, 1).
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  const double radius = std::sqrt(-2.0 * std::log(u1));
  spare_ = radius * std::sin(kTwoPi * u2);
  has_spare_ = true;
  return radius * std::cos(kTwoPi * u2);
}

double Rng::StudentT(double dof, double scale) {
  // t = Z / sqrt(chi2_k / k), chi2_k as a sum of k squared normals.
  int k = static_cast<int>(std::lround(dof));
  if (k < 1) k = 1;
  if (k > 30) k = 30;
  const double z = Normal();
  double chi2 = 0.0;
  for (int i = 0; i < k; ++i) {
    const double n = Normal();
    chi2 += n * n;
  }
  if (chi2 < 1e-300) chi2 = 1e-300;
  return scale * z / std::sqrt(chi2 / k);
}

}  // namespace lostplot::sim
