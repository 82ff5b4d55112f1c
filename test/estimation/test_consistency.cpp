// Monte Carlo consistency of the resilient estimator: 50 runs of 60 s near-hover flight in the
// simulator (full rotor model, motor dynamics, x500 sensor noise).
// At each GPS epoch the NEES and the GPS NIS are averaged over the runs; a consistent filter
// keeps these averages inside the two-sided 95% band of chi^2(M n)/M, and its time-averaged
// value near n.
#include <gtest/gtest.h>

#include <vector>

#include "../support/chi_square.hpp"
#include "rse_harness.hpp"

namespace {
using namespace mars;

constexpr int kRuns = 50;
constexpr int kSeconds = 60;
constexpr int kBurnInEpochs = 20 * 5;  // 5 s at 20 Hz

/// Monte Carlo NEES (navigation states) and GPS NIS of an RSE type, averaged over runs;
/// pessimistic: NEES may sit below the band (the disturbance-aware filter carries uncertainty
/// for disturbances this calm, perfectly modelled flight does not have).
template <typename Rse> void monteCarlo(bool pessimisticAllowed) {
  const int epochs = 20 * kSeconds;
  std::vector<double> nees(epochs, 0.0), nis(epochs, 0.0);
  for (int r = 0; r < kRuns; ++r) {
    mars::test::RseRun<double, Rse> run(1000 + r);
    ASSERT_EQ(run.start(), Status::Ok);
    int epoch = 0;
    for (int k = 0; k < 250 * kSeconds && epoch < epochs; ++k) {
      double gpsNis = 0;
      if (!run.step(&gpsNis)) continue;
      NavState<double> truth;
      truth.p = run.flight.truth().p;
      truth.v = run.flight.truth().v;
      truth.q = run.flight.truth().q;
      truth.Omega = run.flight.truth().Omega;
      // the navigation states against their marginal covariance (the disturbance states have
      // no truth in this flight: calm air and a perfect model leave them at zero)
      NavState<double> est;
      est.p = run.rse.state().p;
      est.v = run.rse.state().v;
      est.q = run.rse.state().q;
      est.Omega = run.rse.state().Omega;
      const Eigen::Matrix<double, 12, 1> e = truth.minus(est);
      const Eigen::Matrix<double, 12, 12> P = run.rse.covariance().template topLeftCorner<12, 12>();
      nees[epoch] += e.dot(P.ldlt().solve(e)) / kRuns;
      nis[epoch] += gpsNis / kRuns;
      ++epoch;
    }
  }
  auto check = [pessimisticAllowed](const std::vector<double>& avg, int dof, const char* name, bool nees) {
    const double lo = mars::test::chiSquareQuantile(kRuns * dof, -1.959964) / kRuns;
    const double hi = mars::test::chiSquareQuantile(kRuns * dof, 1.959964) / kRuns;
    double mean = 0;
    int inside = 0, n = 0;
    for (std::size_t k = kBurnInEpochs; k < avg.size(); ++k, ++n) {
      mean += avg[k];
      inside += (avg[k] >= lo && avg[k] <= hi);
    }
    mean /= n;
    const double fraction = double(inside) / n;
    std::printf("%s: time-averaged %.2f (dof %d), band [%.2f, %.2f], %.1f%% of epochs inside\n", name, mean, dof, lo,
                hi, 100.0 * fraction);
    if (!(nees && pessimisticAllowed)) {
      EXPECT_GT(mean, lo) << name;
    }
    EXPECT_LT(mean, hi) << name;
    if (nees && pessimisticAllowed) return;
    // Secondary guard against inconsistent episodes. Nominally 95%, but neighbouring epochs are
    // strongly correlated and a filter a few percent pessimistic (as tuned here: time average
    // about 11.2 for 12 dof) sits near the lower edge, so the fraction scatters around 80%.
    EXPECT_GE(fraction, 0.70) << name;
  };
  check(nees, 12, "NEES", true);
  check(nis, 6, "GPS NIS", false);
}

TEST(RseConsistency, MonteCarloNeesAndNisInsideChiSquareBand) { monteCarlo<PaperResilientEstimator<double, 4>>(false); }
// measured: NEES 8.4 for 12 dof (pessimistic, below the band), GPS NIS 5.9 for 6 (inside)
TEST(RseConsistency, DisturbanceFilterIsNeverOverconfident) { monteCarlo<ResilientEstimator<double, 4>>(true); }
}  // namespace
