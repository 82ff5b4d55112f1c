// The DAE baseline: trained with the project's own code on simulated attacked flights.
#include <gtest/gtest.h>

#include <mars/sim.hpp>
#include <mars/sim/dae.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

TEST(Dae, TrainsOnSimulatedAttacksAndReportsMse) {
  const auto af = x500<double>();
  std::vector<DaeSample<8>> train, test;
  const AttackKind kinds[] = {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                              AttackKind::EmiSaturation};
  for (int i = 0; i < 4; ++i) {
    collectDaeData<8>(af, kinds[i], 10 + i, 15.0, &train);
    collectDaeData<8>(af, kinds[i], 20 + i, 6.0, &test);  // other seeds: held-out flights
  }
  DenoisingAutoencoder<8, 24> dae;
  const double before = dae.mse(test);
  const auto rep = dae.train(train, test, 4);
  std::printf("DAE: %ld train / %ld test samples, train MSE %.4f, test MSE %.4f (untrained %.2f, raw attacked %.2f)\n",
              rep.trainSamples, rep.testSamples, rep.trainMse, rep.testMse, before, rep.identityTestMse);
  EXPECT_LT(rep.testMse, 0.1 * before);
  EXPECT_LT(rep.testMse, 0.01 * rep.identityTestMse);  // far better than passing the attack through
  EXPECT_LT(rep.trainMse, 0.05);
}
}  // namespace
