// Runs one closed-loop trial on the simulator and reports its outcome and speed.
//   mars_sim_trial [--computer truth|standard|resilient] [--attack none|dos|sideswing|switch|emi]
//                  [--mission hover|track|square|ident] [--cruise M/S] [--seconds S] [--seed N] [--log out.csv]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include <mars/sim.hpp>

int main(int argc, char** argv) {
  using namespace mars;
  using namespace mars::sim;
  std::string computer = "standard", attack = "none", mission = "hover", logPath;
  double cruise = 3.0;  // identification flight only
  TrialConfig cfg;
  cfg.durationS = 60;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--computer") computer = v;
    else if (k == "--attack") attack = v;
    else if (k == "--mission") mission = v;
    else if (k == "--cruise") cruise = std::atof(v.c_str());
    else if (k == "--seconds") cfg.durationS = std::atof(v.c_str());
    else if (k == "--seed") cfg.seed = std::strtoull(v.c_str(), nullptr, 10);
    else if (k == "--log") logPath = v;
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const AttackKind kinds[] = {AttackKind::None, AttackKind::AcousticDoS, AttackKind::AcousticSideSwing,
                              AttackKind::AcousticSwitch, AttackKind::EmiSaturation};
  const char* names[] = {"none", "dos", "sideswing", "switch", "emi"};
  for (int i = 0; i < 5; ++i)
    if (attack == names[i] && i > 0) cfg.attacks[0] = AttackConfig::paper(kinds[i], 10.0);

  const auto af = x500<double>();
  std::unique_ptr<FlightComputer<4>> fc;
  RseParams<double, 4> rp;
  rp.airframe = af;
  if (computer == "truth") fc = std::make_unique<TruthComputer<4>>();
  else if (computer == "resilient") fc = std::make_unique<ResilientComputer<4>>(rp);
  else fc = std::make_unique<StandardComputer<4>>();
  Mission m = mission == "ident"    ? Mission::identification(cfg.start, cruise)
              : mission == "track"  ? Mission::trackingX(cfg.start)
              : mission == "square" ? Mission::square(cfg.start)
                                    : Mission::hover(cfg.start, 1.0);
  CsvLog<4> log;
  const auto t0 = std::chrono::steady_clock::now();
  const TrialResult r = runTrial(af, cfg, m, *fc, logPath.empty() ? nullptr : &log);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("computer %s, attack %s, mission %s, seed %llu\n", computer.c_str(), attack.c_str(), mission.c_str(),
              static_cast<unsigned long long>(cfg.seed));
  std::printf("crashed: %s", r.crashed ? "yes" : "no");
  if (r.crashed) std::printf(" (%s at %.2f s, %.2f s after the attack began)", toString(r.cause), r.crashTimeS, r.survivalS);
  std::printf("\nposition RMSE %.3f m, lateral RMSE %.3f m, rotor-speed fluctuation %.2f rad/s\n", r.positionRmse,
              r.lateralRmse, r.rotorFluctuationRms);
  std::printf("mission complete: %s", r.missionComplete ? "yes" : "no");
  if (r.missionComplete) std::printf(" at %.2f s", r.completionTimeS);
  std::printf("\nsimulated %.1f s in %.3f s wall: %.0fx real time\n", r.simulatedS, wall, r.simulatedS / wall);
  if (!logPath.empty()) {
    if (!log.write(logPath.c_str())) {
      std::fprintf(stderr, "cannot write %s\n", logPath.c_str());
      return 1;
    }
    std::printf("log: %s (%ld rows)\n", logPath.c_str(), log.rows());
  }
  return 0;
}
