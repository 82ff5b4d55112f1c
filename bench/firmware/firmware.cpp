// The MARS firmware benchmark: replays recorded sensor input (inputs.inc) through the float MARS
// step and reports a checksum of the outputs (to compare targets), and on the Cortex-M7 under
// qemu -icount the instructions per control-rate step, per GPS update and per compass update.
#include <cmath>
#include <cstdint>

#include "mars_step.hpp"
#include "platform.hpp"

namespace {

using mars::firmware::Record;

const Record kInputs[] = {
#include MARS_FIRMWARE_INPUTS
};
constexpr int kCount = int(sizeof kInputs / sizeof kInputs[0]);

// --- minimal formatting (no printf: nothing here may allocate) ---
char* putU(char* o, std::uint64_t v) {
  char buf[24];
  int n = 0;
  do buf[n++] = char('0' + v % 10);
  while ((v /= 10) != 0);
  while (n) *o++ = buf[--n];
  return o;
}
char* putS(char* o, const char* s) {
  while (*s) *o++ = *s++;
  return o;
}
/// v with 9 significant digits in scientific notation.
char* putE(char* o, double v) {
  if (v < 0) {
    *o++ = '-';
    v = -v;
  }
  int e = 0;
  if (v > 0) {
    while (v >= 10) v /= 10, ++e;
    while (v < 1) v *= 10, --e;
  }
  const std::uint64_t digits = std::uint64_t(v * 1e8 + 0.5);
  char d[16];
  char* end = putU(d, digits);
  *o++ = d[0];
  *o++ = '.';
  for (char* p = d + 1; p < end; ++p) *o++ = *p;
  *o++ = 'e';
  if (e < 0) *o++ = '-', e = -e;
  return putU(o, std::uint64_t(e));
}
void line(const char* key, std::uint64_t v) {
  char b[96];
  char* o = putS(b, key);
  o = putU(o, v);
  *o++ = '\n';
  *o = 0;
  mars::firmware::platformPuts(b);
}

/// Instructions per tick, from a loop of known length (2 instructions per iteration).
double calibrate() {
#if defined(__arm__)
  const std::uint32_t n = 200000;
  const std::uint32_t t0 = mars::firmware::platformTicks();
  std::uint32_t r = n;
  __asm__ volatile("1: subs %0, %0, #1\n bne 1b\n" : "+r"(r) : : "cc");
  const std::uint32_t t1 = mars::firmware::platformTicks();
  return double(2 * n) / double(mars::firmware::platformElapsed(t0, t1));
#else
  return 0;
#endif
}

struct Cost {
  std::uint64_t ticks{0}, calls{0}, maxTicks{0};
  void add(std::uint32_t t) {
    ticks += t;
    ++calls;
    if (t > maxTicks) maxTicks = t;
  }
};

}  // namespace

int main() {
  using namespace mars::firmware;
  platformInit();
  const double insnPerTick = platformCounts() ? calibrate() : 0;
  const float p0[3] = {0.0f, 0.0f, -10.0f};
  marsInit(p0);
  Cost control, gps, heading, imu, tach, policy;
  double checksum = 0;
  int alarms = 0, maxMode = 0;
  for (int i = 0; i < kCount; ++i) {
    const Record& r = kInputs[i];
    std::uint32_t t0 = platformTicks();
    marsOnImu(r);
    const std::uint32_t t1 = platformTicks();
    marsOnTach(r);
    const std::uint32_t t2 = platformTicks();
    const TickOutput o = marsStep(r.tUs);
    const std::uint32_t t3 = platformTicks();
    control.add(platformElapsed(t0, t3));
    imu.add(platformElapsed(t0, t1));
    tach.add(platformElapsed(t1, t2));
    policy.add(platformElapsed(t2, t3));
    if (r.gpsTimeUs) {
      t0 = platformTicks();
      marsOnGps(r);
      gps.add(platformElapsed(t0, platformTicks()));
    }
    if (r.hasHeading) {
      t0 = platformTicks();
      marsOnHeading(r);
      heading.add(platformElapsed(t0, platformTicks()));
    }
    double s = 0;
    for (int k = 0; k < 4; ++k) s += std::fabs(double(o.q[k]));
    for (int k = 0; k < 3; ++k) s += std::fabs(double(o.omega[k])) + std::fabs(double(o.p[k]));
    s += std::fabs(double(o.score)) * 1e-3 + o.mode;
    checksum += s;
    alarms += o.alarm;
    if (o.mode > maxMode) maxMode = o.mode;
  }
  char b[128];
  char* o = putS(b, "checksum ");
  o = putE(o, checksum);
  *o++ = '\n';
  *o = 0;
  platformPuts(b);
  line("records ", std::uint64_t(kCount));
  line("alarm_ticks ", std::uint64_t(alarms));
  line("max_mode ", std::uint64_t(maxMode));
  if (insnPerTick > 0) {
    auto report = [&](const char* name, const Cost& c) {
      char k[48];
      char* q = putS(k, name);
      q = putS(q, "_insn_mean ");
      *q = 0;
      line(k, std::uint64_t(double(c.ticks) * insnPerTick / double(c.calls ? c.calls : 1) + 0.5));
      q = putS(k, name);
      q = putS(q, "_insn_max ");
      *q = 0;
      line(k, std::uint64_t(double(c.maxTicks) * insnPerTick + 0.5));
      q = putS(k, name);
      q = putS(q, "_calls ");
      *q = 0;
      line(k, c.calls);
    };
    line("insn_per_tick_x1000 ", std::uint64_t(insnPerTick * 1000 + 0.5));
    report("control_step", control);
    report("imu_part", imu);
    report("tach_part", tach);
    report("policy_part", policy);
    report("gps_update", gps);
    report("compass_update", heading);
  }
  platformExit(0);
}
