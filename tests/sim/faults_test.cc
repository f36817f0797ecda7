// Each fault changes what it should: GIVEN the figure-8, WHEN one bundled
// fault file is injected, THEN its own signature appears during the fault
// and the stream's fault column names it exactly then.
#include "lostplot/sim/faults.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "lostplot/sim/simulation.h"
#include "sim_test_util.h"

namespace lostplot::sim {
namespace {

// Means over the samples with t in [start, end).
struct Window {
  double error_mps = 0.0;    // mean |v_est - v_true|
  double nis_per_dof = 0.0;  // mean NIS / dof
  double var_v = 0.0;        // mean trace of the velocity variance
};

Window Measure(const VelocityStream& s, double start_s, double end_s) {
  Window w;
  int n = 0;
  const std::vector<double>& nis = *s.FindExtra("nis");
  const std::vector<double>& dof = *s.FindExtra("nis_dof");
  const std::vector<double>& vx = *s.FindExtra("var_vx");
  const std::vector<double>& vy = *s.FindExtra("var_vy");
  const std::vector<double>& vz = *s.FindExtra("var_vz");
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.t_s[i] < start_s || s.t_s[i] >= end_s) continue;
    w.error_mps += std::sqrt(std::pow(s.vx_mps[i] - s.vx_true_mps[i], 2) +
                             std::pow(s.vy_mps[i] - s.vy_true_mps[i], 2) +
                             std::pow(s.vz_mps[i] - s.vz_true_mps[i], 2));
    w.nis_per_dof += dof[i] > 0 ? nis[i] / dof[i] : 0.0;
    w.var_v += vx[i] + vy[i] + vz[i];
    ++n;
  }
  if (n > 0) {
    w.error_mps /= n;
    w.nis_per_dof /= n;
    w.var_v /= n;
  }
  return w;
}

class FaultsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new ScenarioConfig(testing::Scenario("figure8"));
    SimulationOptions options;
    options.duration_s = 40.0;
    healthy_ = new SimulationResult;
    ASSERT_TRUE(RunSimulation(*scenario_, {}, options, healthy_).ok());
  }
  static void TearDownTestSuite() {
    delete scenario_;
    delete healthy_;
  }
  static SimulationResult Run(const std::vector<FaultSpec>& faults) {
    SimulationOptions options;
    options.duration_s = 40.0;
    SimulationResult r;
    const Status status = RunSimulation(*scenario_, faults, options, &r);
    EXPECT_TRUE(status.ok()) << status.message();
    return r;
  }
  static ScenarioConfig* scenario_;
  static SimulationResult* healthy_;
};
ScenarioConfig* FaultsTest::scenario_ = nullptr;
SimulationResult* FaultsTest::healthy_ = nullptr;

// What each fault must do, relative to the healthy run over the fault's
// window: raise the NIS, raise the velocity error, grow the covariance
// (no updates), or reduce the accepted updates.
enum Effect { kNis = 1, kError = 2, kCovariance = 4, kFewerUpdates = 8 };

TEST_F(FaultsTest, EachFaultChangesWhatItShould) {
  const std::map<std::string, int> expected = {
      {"noise_inflation", kNis},
      {"heavy_tailed_noise", kNis},
      {"uniform_garbage", kNis | kError},
      {"spikes", kNis},
      {"bias_step", kNis | kError},
      {"drift", kError},
      {"scale", kNis | kError},
      {"stuck", kNis | kError},
      {"dropout", kError | kCovariance | kFewerUpdates},
      {"delay", kNis | kError},
      {"time_offset", kNis | kError},
      {"intermittent", kCovariance | kFewerUpdates},
      {"imu_vibration", kNis | kError},
      {"imu_bias_step", kNis | kError},
      {"degeneracy", kError},
      {"degeneracy_wrong", kNis | kError},
      {"moving_reference", kError},
  };
  for (const std::string& name : testing::AllFaultFiles()) {
    SCOPED_TRACE(name);
    // GIVEN the fault file
    const std::vector<FaultSpec> faults = testing::Faults(name);
    ASSERT_FALSE(faults.empty());
    double start = 1e9, end = 0.0;
    for (const FaultSpec& f : faults) {
      start = std::min(start, f.start_s);
      end = std::max(end, f.end_s());
    }
    // WHEN injected into the figure-8
    const SimulationResult r = Run(faults);
    ASSERT_EQ(r.summary.outcome, RunOutcome::kCompleted) << r.summary.detail;
    // THEN the fault column names it exactly while a fault is active
    for (std::size_t i = 0; i < r.stream.size(); ++i) {
      bool active = false;
      for (const FaultSpec& f : faults)
        active = active || f.Active(r.stream.t_s[i]);
      ASSERT_EQ(r.stream.fault[i], active ? faults[0].name : "")
          << "t " << r.stream.t_s[i];
    }
    // AND its signature shows over the fault window
    const Window h = Measure(healthy_->stream, start, end);
    const Window f = Measure(r.stream, start, end);
    const int effect = expected.at(name);
    if (effect & kNis) {
      EXPECT_GT(f.nis_per_dof, 3.0 * h.nis_per_dof);
    }
    if (effect & kError) {
      EXPECT_GT(f.error_mps, 2.0 * h.error_mps);
    }
    if (effect & kCovariance) {
      EXPECT_GT(f.var_v, 3.0 * h.var_v);
    }
    if (effect & kFewerUpdates) {
      EXPECT_LT(r.summary.updates_accepted,
                healthy_->summary.updates_accepted - 50);
    }
    // AND before the fault the run is the healthy one, sample for sample
    const Window before_h = Measure(healthy_->stream, 2.0, start - 0.1);
    const Window before_f = Measure(r.stream, 2.0, start - 0.1);
    EXPECT_EQ(before_h.error_mps, before_f.error_mps);
  }
}

TEST(FaultInjectorTest, DropoutAndStuckActOnlyWhileActive) {
  ScenarioConfig scenario = testing::Scenario("figure8");
  FaultSpec dropout;
  dropout.name = "d";
  dropout.type = FaultType::kDropout;
  dropout.sensor = "primary";
  dropout.start_s = 1.0;
  dropout.duration_s = 1.0;
  FaultInjector injector({dropout}, scenario, 1);
  EXPECT_FALSE(injector.Lost(0, 0.99));
  EXPECT_TRUE(injector.Lost(0, 1.0));
  EXPECT_TRUE(injector.Lost(0, 1.99));
  EXPECT_FALSE(injector.Lost(0, 2.0));
  EXPECT_EQ(injector.ActiveNames(1.5), "d");
  EXPECT_EQ(injector.ActiveNames(2.5), "");
}

TEST(FaultInjectorTest, DriftKeepsItsOffsetAfterItEnds) {
  ScenarioConfig scenario = testing::Scenario("figure8");
  FaultSpec drift;
  drift.name = "drift";
  drift.type = FaultType::kDrift;
  drift.sensor = "vo";
  drift.start_s = 1.0;
  drift.duration_s = 2.0;
  drift.vector = Eigen::Vector3d(0.5, 0.0, 0.0);
  FaultInjector injector({drift}, scenario, 1);
  const Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  Eigen::Quaterniond attitude = q;
  injector.Apply(0, 2.0, Eigen::Vector3d::Zero(), q, Eigen::Vector3d::Zero(),
                 &value, &attitude);
  EXPECT_NEAR(value.x(), 0.5, 1e-12);
  value.setZero();
  injector.Apply(0, 10.0, Eigen::Vector3d::Zero(), q, Eigen::Vector3d::Zero(),
                 &value, &attitude);
  EXPECT_NEAR(value.x(), 1.0, 1e-12);  // 0.5 m/s for 2 s, kept
}

}  // namespace
}  // namespace lostplot::sim
