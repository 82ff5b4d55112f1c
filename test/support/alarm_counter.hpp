#pragma once
// A MARS flight computer for closed-loop tests that counts the system alarms it raises and
// records the time of the first.
#include <cstdint>

#include <mars/mars.hpp>
#include <mars/sim.hpp>

namespace mars::test {

struct AlarmCounter : sim::MarsComputer<4> {
  explicit AlarmCounter(const MarsParams<double, 4>& p) : sim::MarsComputer<4>(p) {}
  void onTachometers(std::int64_t tUs, const RotorSpeeds<double, 4>& w) override {
    sim::MarsComputer<4>::onTachometers(tUs, w);
    if (lastOutput().alarm && firstAlarmS < 0) firstAlarmS = double(tUs) * 1e-6;
    alarms += lastOutput().alarm && !wasAlarm;
    wasAlarm = lastOutput().alarm;
  }
  double firstAlarmS{-1};  ///< s, -1 before the first alarm
  int alarms{0};           ///< alarms raised (rising edges)
  bool wasAlarm{false};
};

}  // namespace mars::test
