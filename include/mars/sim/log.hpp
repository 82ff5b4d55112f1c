#pragma once
/// @file
/// The simulation's CSV log: one documented schema (version 1) that the identification
/// tool and the plots read. One row per rate-loop tick. Columns, in order:
///   t_s                                 time, s
///   true_px,true_py,true_pz             true position, NED, m
///   true_vx,true_vy,true_vz             true velocity, NED, m/s
///   true_qw,true_qx,true_qy,true_qz     true attitude, body->earth
///   true_wx,true_wy,true_wz             true body rate, FRD, rad/s
///   true_fx,true_fy,true_fz             true specific force, FRD, m/s^2
///   gyro_x..z, acc_x..z, imu_fresh      last IMU sample as delivered (after any attack)
///   omega1..N                           true rotor speeds, rad/s
///   tach1..N                            last tachometer sample, rad/s
///   cmd1..N                             rotor-speed commands, rad/s
///   gps_px..pz, gps_vx..vz, gps_fresh   last GPS/mocap fix
///   compass_rad, compass_fresh          last compass heading
///   est_px..pz, est_vx..vz, est_qw..qz, est_wx..wz   estimate fed to the controller
///   rse_qw..qz, rse_wx..wz              resilient estimate (zeros if none runs)
///   attack_active, det_score, alarm, mode
/// "fresh" is 1 on the row of the first tick after a new sample arrived.

#include <charconv>
#include <cstdio>
#include <string>

#include "mars/estimation/state.hpp"
#include "mars/model/dynamics.hpp"
#include "mars/model/wrench.hpp"
#include "mars/sim/sensors.hpp"

namespace mars::sim {

/// Everything one log row holds.
template <int N> struct LogRow {
  double t{0};
  RigidBodyState<double> truth{};
  Vector3<double> specificForce{Vector3<double>::Zero()};
  ImuReading imu{};
  bool imuFresh{false};
  RotorSpeeds<double, N> omega{RotorSpeeds<double, N>::Zero()}, tach{RotorSpeeds<double, N>::Zero()},
      cmd{RotorSpeeds<double, N>::Zero()};
  GpsFix gps{};
  bool gpsFresh{false};
  double compass{0};
  bool compassFresh{false};
  Estimate<double> est{}, rse{};
  bool attackActive{false};
  double score{0};
  bool alarm{false};
  int mode{0};
};

/// Accumulates rows in memory (deterministic text) and writes them out on request.
template <int N> class CsvLog {
 public:
  CsvLog() { header(); }

  void add(const LogRow<N>& r) {
    put(r.t);
    put3(r.truth.p);
    put3(r.truth.v);
    putq(r.truth.q);
    put3(r.truth.Omega);
    put3(r.specificForce);
    put3(r.imu.gyro);
    put3(r.imu.accel);
    puti(r.imuFresh);
    putn(r.omega);
    putn(r.tach);
    putn(r.cmd);
    put3(r.gps.p);
    put3(r.gps.v);
    puti(r.gpsFresh);
    put(r.compass);
    puti(r.compassFresh);
    put3(r.est.p);
    put3(r.est.v);
    putq(r.est.q);
    put3(r.est.Omega);
    putq(r.rse.q);
    put3(r.rse.Omega);
    puti(r.attackActive);
    put(r.score);
    puti(r.alarm);
    puti(r.mode, '\n');
    ++rows_;
  }

  const std::string& text() const { return buf_; }
  long rows() const { return rows_; }

  /// Writes the log to path; returns false on I/O failure.
  bool write(const char* path) const {
    std::FILE* f = std::fopen(path, "w");
    if (!f) return false;
    const bool ok = std::fwrite(buf_.data(), 1, buf_.size(), f) == buf_.size();
    return std::fclose(f) == 0 && ok;
  }

 private:
  void header() {
    buf_ =
        "t_s,true_px,true_py,true_pz,true_vx,true_vy,true_vz,true_qw,true_qx,true_qy,true_qz,"
        "true_wx,true_wy,true_wz,true_fx,true_fy,true_fz,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,imu_fresh";
    for (const char* base : {"omega", "tach", "cmd"})
      for (int i = 1; i <= N; ++i) buf_ += "," + std::string(base) + std::to_string(i);
    buf_ +=
        ",gps_px,gps_py,gps_pz,gps_vx,gps_vy,gps_vz,gps_fresh,compass_rad,compass_fresh,"
        "est_px,est_py,est_pz,est_vx,est_vy,est_vz,est_qw,est_qx,est_qy,est_qz,est_wx,est_wy,est_wz,"
        "rse_qw,rse_qx,rse_qy,rse_qz,rse_wx,rse_wy,rse_wz,attack_active,det_score,alarm,mode\n";
  }
  // Shortest round-trip text (std::to_chars): exact, locale-free and fast.
  void put(double v, char sep = ',') {
    char s[40];
    char* e = std::to_chars(s, s + sizeof s - 1, v).ptr;
    *e++ = sep;
    buf_.append(s, std::size_t(e - s));
  }
  void puti(long v, char sep = ',') {
    char s[24];
    char* e = std::to_chars(s, s + sizeof s - 1, v).ptr;
    *e++ = sep;
    buf_.append(s, std::size_t(e - s));
  }
  void put3(const Vector3<double>& v) {
    for (int i = 0; i < 3; ++i) put(v(i));
  }
  void putq(const Quaternion<double>& q) {
    put(q.w());
    put(q.x());
    put(q.y());
    put(q.z());
  }
  void putn(const RotorSpeeds<double, N>& w) {
    for (int i = 0; i < N; ++i) put(w(i));
  }

  std::string buf_;
  long rows_{0};
};

}  // namespace mars::sim
