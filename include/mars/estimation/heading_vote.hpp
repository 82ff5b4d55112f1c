#pragma once
/// @file
/// A vote on the heading between the compass, the gyroscope and the rotor model, to tell a
/// compass that drifts off (a magnetic disturbance that grows) from an IMU attack. Two yaw tracks
/// are pulled by the compass with the same second-order gains: one turned by the gyroscope's
/// yaw rate (its offset tracked), one by the rotor model's yaw acceleration (its rate tracked).
/// With a sound gyroscope and model both follow the compass with the same lag, so they agree
/// with each other whatever the compass does: a compass that both leave behind while they agree
/// is the odd one out. A gyroscope under attack leaves its track alone (the compass and the model
/// agree): that is the detector's case, not this one. On a vehicle whose yaw model is poor the
/// tracks disagree and no verdict is given: nothing changes.

#include <cmath>
#include <cstdint>

#include "mars/core/math.hpp"
#include "mars/core/time.hpp"

namespace mars {

/// HeadingVote's thresholds.
template <typename Scalar> struct HeadingVoteParams {
  bool enabled{true};
  /// Time constant of the compass's pull on both tracks, s (critically damped: gains 2/T, 1/T^2).
  Scalar timeConstantS{Scalar(4)};
  /// The compass is off both tracks by more than this (rad, averaged over averageS), ...
  Scalar disagree{Scalar(0.07)};
  /// ... while the tracks are within agreeFraction of that difference of each other.
  Scalar agreeFraction{Scalar(0.5)};
  Scalar averageS{Scalar(0.25)};
  /// No verdict while the vehicle turns faster than this (rad/s, the gyroscope's yaw rate over
  /// averageS): a compass late on the IMU by its latency is off by the turn meanwhile.
  Scalar maxYawRate{Scalar(0.2)};
  /// A compass held out returns when it is within this of the gyroscope's track (rad, averaged
  /// over averageS), or after holdS at the latest.
  Scalar release{Scalar(0.035)};
  Scalar holdS{Scalar(30)};
};

/// The vote (see the file comment). Feed the gyroscope's earth yaw rate (gyro), the model's
/// body-z angular acceleration with its Euler factors (model), each at its rate, and every
/// compass heading; held() says whether the compass is to be held out of the estimators.
template <typename Scalar> class HeadingVote {
 public:
  using Params = HeadingVoteParams<Scalar>;
  explicit HeadingVote(const Params& p = {}) : p_(p) {}

  void reset() { *this = HeadingVote(p_); }
  const Params& params() const { return p_; }

  /// The gyroscope's earth yaw rate (rad/s) over dt.
  void gyro(Scalar dt, Scalar yawRate) {
    if (!started_ || !valid(dt) || !std::isfinite(yawRate)) return;
    psiG_ = wrapPi(Scalar(psiG_ + dt * (yawRate - biasG_)));
    rateG_ = yawRate - biasG_;
    const Scalar a = dt < p_.averageS ? dt / p_.averageS : Scalar(1);
    turnG_ += a * (rateG_ - turnG_);
  }
  /// The rotor model over dt: its body-z angular acceleration (rad/s^2) turns the track's body-z
  /// rate r, and the heading turns at a + b r (the Euler yaw rate: a = sin(roll) q / cos(pitch),
  /// b = cos(roll) / cos(pitch), with the resilient estimate's attitude and pitch rate q).
  void model(Scalar dt, Scalar zAcceleration, Scalar a, Scalar b) {
    if (!started_ || !valid(dt) || !std::isfinite(zAcceleration) || !std::isfinite(a) || !(b > Scalar(0.1))) return;
    psiM_ = wrapPi(Scalar(psiM_ + dt * (a + b * rateM_)));
    rateM_ += dt * zAcceleration;
    b_ = b;
  }
  /// One compass heading at tUs; yawRate is the model track's starting body-z rate at the first one.
  /// Returns held().
  /// level: the vehicle's tilt is under about 45 deg (the yaw rates are then well defined); a
  /// heading that is not restarts both tracks from the next level one, and releases a hold.
  /// imuTrusted: no IMU alarm is raised. While it is not, no verdict is given (the gyroscope may
  /// be what is wrong), a hold is released against the model track alone, and both tracks start
  /// again from the compass once the IMU is trusted again (unless held: then from the model's).
  bool compass(std::int64_t tUs, Scalar psi, Scalar yawRate, bool level = true, bool imuTrusted = true) {
    if (!p_.enabled || !std::isfinite(psi)) return held_;
    if (!level) {
      started_ = held_ = stepped_ = false;
      return false;
    }
    if (!started_) {
      psiG_ = psiM_ = psi;
      rateM_ = std::isfinite(yawRate) ? yawRate : Scalar(0);
      lastUs_ = tUs;
      lastEG_ = avgG_ = avgM_ = biasG_ = Scalar(0);
      started_ = true;
      return held_;
    }
    if (tUs <= lastUs_) return held_;
    const Scalar dt = Scalar(tUs - lastUs_) * Scalar(1e-6);
    lastUs_ = tUs;
    if (!valid(dt)) return held_;
    using std::abs;
    const Scalar a = dt < p_.averageS ? dt / p_.averageS : Scalar(1);
    if (!imuTrusted) {
      gyroStale_ = true;
      if (held_) {
        avgM_ += a * (wrapPi(Scalar(psi - psiM_)) - avgM_);
        if (!(abs(avgM_) < p_.release) && tUs < heldUntilUs_) return true;
        held_ = false;
      }
      psiG_ = psiM_;  // the model track follows the compass meanwhile
    }
    if (gyroStale_ && imuTrusted && !held_) {  // both tracks start again from this heading
      started_ = gyroStale_ = false;
      return compass(tUs, psi, yawRate, level, imuTrusted);
    }
    const Scalar eG = wrapPi(Scalar(psi - psiG_)), eM = wrapPi(Scalar(psi - psiM_));
    if (held_) {  // the tracks run open while the compass is held out
      avgG_ += a * (eG - avgG_);
      const bool back = abs(avgG_) < p_.release;
      if (!back && tUs < heldUntilUs_) return true;
      held_ = false;
      avgG_ = avgM_ = Scalar(0);
      lastEG_ = eG;
      if (!back) {  // held for holdS: the compass as it reads now is the reference again
        started_ = false;
        return compass(tUs, psi, yawRate, level, imuTrusted);
      }
    }
    // a step of the compass (twice disagree from one heading to the next) is a jump, the
    // estimators' case (AidingParams::headingJumpHoldUs), not a drift: the tracks run open until
    // the compass is back within disagree of them
    if (abs(wrapPi(Scalar(eG - lastEG_))) > Scalar(2) * p_.disagree) stepped_ = true;
    lastEG_ = eG;
    if (stepped_) {
      if (!(abs(eG) < p_.disagree)) return false;
      stepped_ = false;
      avgG_ = avgM_ = Scalar(0);
    }
    const Scalar T = p_.timeConstantS, k1 = Scalar(2) / T, k2 = Scalar(1) / (T * T);
    avgG_ += a * (eG - avgG_);
    avgM_ += a * (eM - avgM_);
    const bool off = imuTrusted && abs(turnG_) < p_.maxYawRate && abs(avgG_) > p_.disagree &&
                     abs(avgM_) > p_.disagree && avgG_ * avgM_ > Scalar(0);
    const bool agree = abs(avgG_ - avgM_) < p_.agreeFraction * (abs(avgG_) < abs(avgM_) ? abs(avgG_) : abs(avgM_));
    if (off && agree) {
      held_ = true;
      ++verdicts_;
      heldUntilUs_ = tUs + durationUs(p_.holdS);
      avgG_ = eG;  // the release judges the compass against the gyroscope's track from here
      return true;
    }
    psiG_ = wrapPi(Scalar(psiG_ + k1 * dt * eG));
    biasG_ -= k2 * dt * eG;
    psiM_ = wrapPi(Scalar(psiM_ + k1 * dt * eM));
    rateM_ += k2 * dt * eM / b_;
    return false;
  }

  /// Whether the compass is held out now.
  bool held() const { return held_; }
  /// Times the compass was found drifting off.
  std::uint32_t verdicts() const { return verdicts_; }
  /// The model track's heading and body-z rate.
  Scalar modelHeading() const { return psiM_; }
  Scalar modelYawRate() const { return rateM_; }
  /// The gyroscope track's heading and its last yaw rate (offset taken off).
  Scalar gyroHeading() const { return psiG_; }
  Scalar gyroYawRate() const { return rateG_; }

 private:
  bool valid(Scalar dt) const { return dt > Scalar(0) && dt < Scalar(1); }
  Params p_;
  Scalar psiG_{0}, biasG_{0}, rateG_{0}, turnG_{0}, b_{1}, psiM_{0}, rateM_{0}, avgG_{0}, avgM_{0}, lastEG_{0};
  std::int64_t lastUs_{0}, heldUntilUs_{0};
  bool started_{false}, held_{false}, stepped_{false}, gyroStale_{false};
  std::uint32_t verdicts_{0};
};

}  // namespace mars
