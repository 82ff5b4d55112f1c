// The DAE baseline: trained with the project's own code on simulated attacked flights, it
// denoises held-out attacked data and flies the vehicle stably without attack.
#include <gtest/gtest.h>

#include <memory>

#include <mars/sim.hpp>
#include <mars/sim/dae.hpp>

namespace {
using namespace mars;
using namespace mars::sim;

TEST(Dae, TrainsOnSimulatedAttacksAndFliesStablyWithoutAttack) {
  const auto af = x500<double>();
  std::vector<DaeSample<8>> train, test;
  const AttackKind kinds[] = {AttackKind::AcousticDoS, AttackKind::AcousticSideSwing, AttackKind::AcousticSwitch,
                              AttackKind::EmiSaturation};
  for (int i = 0; i < 4; ++i) {
    collectDaeData<8>(af, kinds[i], 10 + i, 30.0, &train);
    collectDaeData<8>(af, kinds[i], 20 + i, 15.0, &test);  // other seeds: held-out flights
  }
  for (int i = 0; i < 12; ++i) collectDaeData<8>(af, AttackKind::None, 50 + i, 30.0, &train);
  auto dae = std::make_shared<DenoisingAutoencoder<8, 48>>();
  const double before = dae->mse(test);
  const auto rep = dae->train(train, test, 12);
  std::printf("DAE: %ld train / %ld test samples, train MSE %.4f, test MSE %.4f (untrained %.2f, raw attacked %.2f)\n",
              rep.trainSamples, rep.testSamples, rep.trainMse, rep.testMse, before, rep.identityTestMse);
  EXPECT_LT(rep.testMse, 0.05 * before);
  EXPECT_LT(rep.testMse, 0.001 * rep.identityTestMse);  // far better than passing the attack through
  EXPECT_LT(rep.trainMse, 0.01);

  // Engaged from the start, with no attack: the closed loop on the denoised IMU is stable.
  MarsParams<double, 4> mp;
  mp.resilient.airframe = af;
  DaeComputer<4, 8, 48> fc(mp, dae, {}, /*alwaysEngaged=*/true);
  TrialConfig cfg;
  cfg.durationS = 30;
  Mission m = Mission::hover(cfg.start, 1.0);
  const TrialResult r = runTrial(af, cfg, m, fc);
  std::printf("DAE always engaged, no attack: RMSE %.3f m, rotor fluctuation %.1f rad/s\n", r.positionRmse,
              r.rotorFluctuationRms);
  EXPECT_FALSE(r.crashed);
  EXPECT_LT(r.positionRmse, 0.2);
}
}  // namespace
