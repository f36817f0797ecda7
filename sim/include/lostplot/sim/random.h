// Deterministic random numbers for the simulation.
//
// Every run must be byte-identical for a seed on every platform, so the
// generator (xoshiro256**) and the transforms (Box-Muller, Student-t by ratio
// of normals and a chi-square sum) are ours, not the standard library's
// implementation-defined distributions. Each noise source gets its own
// generator, derived from the run seed and a fixed stream name, so adding a
// fault does not change the noise of any sensor.
#pragma once

#include <cstdint>
#include <string_view>

namespace lostplot::sim {

// Mixes `value` with SplitMix64 (Steele, Lea, Flood 2014).
std::uint64_t SplitMix64(std::uint64_t value);

// The seed of the generator called `stream` in the run seeded `run_seed`
// (FNV-1a of the name, mixed with the seed).
std::uint64_t DeriveSeed(std::uint64_t run_seed, std::string_view stream);

// xoshiro256** (Blackman and Vigna 2018) with Gaussian, uniform and
// Student-t draws. Not thread-safe; use one per thread and noise source.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1);

  // A uniformly distributed 64-bit value.
  std::uint64_t Next();
  // Uniform in [0, 1), 53 bits.
  double Uniform();
  // Uniform in [low, high).
  double Uniform(double low, double high) {
    return low + (high - low) * Uniform();
  }
  // Standard normal (Box-Muller; the second value is kept for the next call).
  double Normal();
  // Normal with standard deviation `sigma`.
  double Normal(double sigma) { return sigma * Normal(); }
  // Student-t with `dof` degrees of freedom (dof > 0; 1 is Cauchy), scaled by
  // `scale`. Integer dof up to 30 are exact; larger or fractional dof use the
  // nearest integer at least 1.
  double StudentT(double dof, double scale);

 private:
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace lostplot::sim
