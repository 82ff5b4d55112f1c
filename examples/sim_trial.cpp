// Runs one closed-loop trial on the simulator and reports its outcome and speed.
//   mars_sim_trial --help lists the options (computer, attack, mission, duration, seed, log file)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <mars/sim.hpp>

int main(int argc, char** argv) {
  using namespace mars;
  using namespace mars::sim;
  std::string computer = "standard", attack = "none", mission = "hover", logPath;
  double cruise = 3.0;  // identification flight only
  TrialConfig cfg;
  cfg.durationS = 60;
  CLI::App app{"mars_sim_trial: one closed-loop trial on the simulator", "mars_sim_trial"};
  app.add_option("--computer", computer, "flight computer")
      ->check(CLI::IsMember({"truth", "standard", "resilient"}))
      ->capture_default_str();
  app.add_option("--attack", attack, "IMU attack from t = 10 s")
      ->check(CLI::IsMember({"none", "dos", "sideswing", "switch", "emi"}))
      ->capture_default_str();
  app.add_option("--mission", mission, "mission")
      ->check(CLI::IsMember({"hover", "track", "square", "ident"}))
      ->capture_default_str();
  app.add_option("--cruise", cruise, "identification flight speed, m/s")
      ->check(CLI::Range(0.1, 30.0))
      ->capture_default_str();
  app.add_option("--seconds", cfg.durationS, "simulated time, s")->check(CLI::Range(0.01, 1e6))->capture_default_str();
  app.add_option("--seed", cfg.seed, "random seed")->capture_default_str();
  app.add_option("--log", logPath, "write the flight log (CSV) here");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "mars_sim_trial: %s\n", e.what());
    return 2;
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
  if (computer == "truth")
    fc = std::make_unique<TruthComputer<4>>();
  else if (computer == "resilient")
    fc = std::make_unique<ResilientComputer<4>>(rp);
  else
    fc = std::make_unique<StandardComputer<4>>();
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
  if (r.crashed)
    std::printf(" (%s at %.2f s, %.2f s after the attack began)", toString(r.cause), r.crashTimeS, r.survivalS);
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
