#pragma once
/// @file
/// Missions: hover, 10 m tracking along earth X, way-point visiting and square tracking,
/// all as a way-point follower whose set-point moves along each leg at a cruise speed (PX4's
/// mission "carrot"). A recovery policy can interrupt it (brake, hold) and resume it.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/recovery/policy.hpp"
#include "mars/sim/controller.hpp"

namespace mars::sim {

class Mission {
 public:
  static constexpr int kMaxWaypoints = 16;

  /// Hover at p for holdS seconds.
  static Mission hover(const Vector3<double>& p, double holdS, double yaw = 0) {
    Mission m;
    m.add(p);
    m.start_ = p;
    m.finalHoldS_ = holdS;
    m.yaw_ = yaw;
    return m;
  }
  /// The paper's dynamic mission: lengthM along earth X at fixed altitude, starting at p0.
  static Mission trackingX(const Vector3<double>& p0, double lengthM = 10.0, double cruise = 1.0, double hold = 2.0) {
    Mission m;
    m.start_ = p0;
    m.add(p0 + Vector3<double>(lengthM, 0, 0));
    m.cruise_ = cruise;
    m.finalHoldS_ = hold;
    return m;
  }
  /// A square of side sideM at the altitude of p0, visited clockwise seen from above.
  static Mission square(const Vector3<double>& p0, double sideM = 5.0, double cruise = 1.0) {
    Mission m;
    m.start_ = p0;
    m.add(p0 + Vector3<double>(sideM, 0, 0));
    m.add(p0 + Vector3<double>(sideM, sideM, 0));
    m.add(p0 + Vector3<double>(0, sideM, 0));
    m.add(p0);
    m.cruise_ = cruise;
    return m;
  }
  /// Visit the given way-points (at most kMaxWaypoints) from p0.
  template <int K>
  static Mission waypoints(const Vector3<double>& p0, const std::array<Vector3<double>, K>& wps, double cruise = 1.0) {
    static_assert(K <= kMaxWaypoints, "too many way-points");
    Mission m;
    m.start_ = p0;
    for (const auto& w : wps) m.add(w);
    m.cruise_ = cruise;
    return m;
  }

  /// A system-identification flight: legs in eight directions at the given cruise speed, with
  /// a climb and a descent, and a new yaw (+-90 deg steps) at every way-point, so that speed,
  /// body rates and yaw torque all vary (what mars-identify needs to separate the coefficients).
  static Mission identification(const Vector3<double>& p0, double cruise = 3.0, double legM = 12.0) {
    Mission m;
    m.start_ = p0;
    const double d = legM, h = legM / std::sqrt(2.0);
    const Vector3<double> legs[] = {{d, 0, 0},  {0, d, 0}, {-h, -h, -2}, {0, 0, 0},  {-d, 0, 0},
                                    {0, -d, 0}, {h, h, 2}, {h, -h, 0},   {-h, h, 0}, {d, 0, 0}};
    const double yaws[] = {0.0, 1.5708, 3.1416, -1.5708, 0.0, 1.5708, -1.5708, 0.7854, -0.7854, 0.0};
    Vector3<double> p = p0;
    for (int i = 0; i < 10; ++i) {
      p += legs[i];
      m.add(p);
      m.wpYaw_[std::size_t(m.count_ - 1)] = yaws[i];
    }
    m.perWaypointYaw_ = true;
    m.cruise_ = cruise;
    m.acceptRadius_ = 0.5;
    return m;
  }

  /// count random way-points within +-radiusM (horizontal) and +-2 m (vertical) of p0, deterministic
  /// from seed, flown at cruise; with yawSteps each way-point also has a random heading.
  static Mission randomWaypoints(const Vector3<double>& p0, std::uint64_t seed, int count = 12, double radiusM = 10.0,
                                 double cruise = 2.0, bool yawSteps = true) {
    Mission m;
    m.start_ = p0;
    std::uint64_t s = seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
    auto uniform = [&s] {  // splitmix64 -> [0, 1)
      std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      return double((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
    };
    for (int i = 0; i < std::min(count, kMaxWaypoints); ++i) {
      m.add(p0 +
            Vector3<double>(radiusM * (2 * uniform() - 1), radiusM * (2 * uniform() - 1), 2.0 * (2 * uniform() - 1)));
      m.wpYaw_[std::size_t(m.count_ - 1)] = yawSteps ? kPi * (2 * uniform() - 1) : 0.0;
    }
    m.perWaypointYaw_ = true;
    m.cruise_ = cruise;
    m.acceptRadius_ = 0.5;
    return m;
  }

  /// The set-point at time t for the vehicle at position p (estimate).
  Setpoint setpoint(double t, const Vector3<double>& p) {
    if (!started_) {
      started_ = true;
      legStart_ = start_;
      carrot_ = start_;
      lastT_ = t;
    }
    const double dt = std::max(0.0, t - lastT_);
    lastT_ = t;
    Setpoint sp;
    sp.yaw = perWaypointYaw_ ? wpYaw_[std::size_t(std::min(index_, count_ - 1))] : yaw_;
    if (override_ == MissionOverride::Brake) {  // pure velocity damping: the set-point rides along
      hold_ = p;
      sp.p = p;
      return sp;
    }
    if (override_ == MissionOverride::Hold) {  // hover where braking ended
      sp.p = hold_;
      return sp;
    }
    if (index_ >= count_) {
      sp.p = wp_[count_ - 1];
      return sp;
    }
    const Vector3<double> target = wp_[index_];
    const Vector3<double> leg = target - legStart_;
    const double len = leg.norm();
    if (len < 1e-9 || (carrot_ - target).norm() < 1e-9) {
      carrot_ = target;
    } else {
      const Vector3<double> dir = leg / len;
      // advance the carrot, but never run more than 1 m ahead of the vehicle along the leg (a
      // vehicle that overshoots ahead of the carrot must not freeze it: with the velocity
      // feed-forward it would settle vFF / Kp ahead and wait forever)
      if ((carrot_ - p).dot(dir) < 1.0) carrot_ += dir * std::min(cruise_ * dt, (target - carrot_).norm());
      sp.vFF = (carrot_ - target).norm() > 1e-6 ? Vector3<double>(dir * cruise_) : Vector3<double>::Zero();
    }
    sp.p = carrot_;
    if ((p - target).norm() < acceptRadius_) {
      holdTime_ += dt;
      const bool last = index_ + 1 == count_;
      if (!last || holdTime_ >= finalHoldS_) {
        legStart_ = target;
        carrot_ = target;
        ++index_;
        holdTime_ = 0;
        if (index_ >= count_) completeT_ = t;
      }
    } else {
      holdTime_ = 0;
    }
    return sp;
  }

  /// Interrupts (Brake/Hold at the current position p) or resumes (None) the mission.
  void setOverride(MissionOverride o, const Vector3<double>& p) {
    if (o != MissionOverride::None && override_ == MissionOverride::None) hold_ = p;
    if (o == MissionOverride::None && override_ != MissionOverride::None) {
      legStart_ = p;  // resume the current leg from where the vehicle is
      carrot_ = p;
    }
    override_ = o;
  }
  MissionOverride override() const { return override_; }

  bool complete() const { return index_ >= count_; }
  /// Time the last way-point was reached and held (s), or -1.
  double completionTime() const { return completeT_; }
  int currentWaypoint() const { return index_; }
  const Vector3<double>& waypoint(int i) const { return wp_[i]; }
  int waypointCount() const { return count_; }
  const Vector3<double>& start() const { return start_; }
  double cruiseSpeed() const { return cruise_; }

 private:
  void add(const Vector3<double>& p) {
    if (count_ < kMaxWaypoints) wp_[count_++] = p;
  }

  std::array<Vector3<double>, kMaxWaypoints> wp_{};
  int count_{0};
  int index_{0};
  Vector3<double> start_{Vector3<double>::Zero()}, legStart_{Vector3<double>::Zero()};
  Vector3<double> carrot_{Vector3<double>::Zero()}, hold_{Vector3<double>::Zero()};
  double cruise_{1.0}, acceptRadius_{0.3}, finalHoldS_{0}, holdTime_{0}, yaw_{0};
  double lastT_{0}, completeT_{-1};
  bool started_{false};
  std::array<double, kMaxWaypoints> wpYaw_{};
  bool perWaypointYaw_{false};
  MissionOverride override_{MissionOverride::None};
};

}  // namespace mars::sim
