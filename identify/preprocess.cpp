#include "preprocess.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include <Eigen/Dense>

namespace mars::identify {

void savitzkyGolay(int h, std::vector<double>& smooth, std::vector<double>& derivative) {
  const int n = 2 * h + 1;
  Eigen::MatrixXd A(n, 3);
  for (int i = 0; i < n; ++i) {
    const double k = i - h;
    A(i, 0) = 1;
    A(i, 1) = k;
    A(i, 2) = k * k;
  }
  const Eigen::MatrixXd P = (A.transpose() * A).inverse() * A.transpose();  // 3 x n
  smooth.assign(std::size_t(n), 0);
  derivative.assign(std::size_t(n), 0);
  for (int i = 0; i < n; ++i) {
    smooth[std::size_t(i)] = P(0, i);
    derivative[std::size_t(i)] = P(1, i);
  }
}

namespace {

/// Linear interpolation of stream s at times tg (all inside s's span).
std::vector<double> resample(const Stream& s, const std::vector<double>& tg) {
  std::vector<double> out(tg.size() * std::size_t(s.dim));
  std::size_t j = 0;
  for (std::size_t i = 0; i < tg.size(); ++i) {
    while (j + 2 < s.size() && s.t[j + 1] < tg[i]) ++j;
    const double span = s.t[j + 1] - s.t[j];
    const double u = std::clamp((tg[i] - s.t[j]) / span, 0.0, 1.0);
    for (int c = 0; c < s.dim; ++c)
      out[i * std::size_t(s.dim) + std::size_t(c)] = (1 - u) * s.at(j, c) + u * s.at(j + 1, c);
  }
  return out;
}

/// Quaternions: sign made continuous first, then linear interpolation and normalisation.
std::vector<Quaternion<double>> resampleQuat(const Stream& s, const std::vector<double>& tg) {
  Stream c = s;
  for (std::size_t i = 1; i < c.size(); ++i) {
    double dot = 0;
    for (int k = 0; k < 4; ++k) dot += c.v[4 * i + std::size_t(k)] * c.v[4 * (i - 1) + std::size_t(k)];
    if (dot < 0)
      for (int k = 0; k < 4; ++k) c.v[4 * i + std::size_t(k)] = -c.v[4 * i + std::size_t(k)];
  }
  const std::vector<double> r = resample(c, tg);
  std::vector<Quaternion<double>> q(tg.size());
  for (std::size_t i = 0; i < tg.size(); ++i) {
    q[i] = Quaternion<double>(r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]);
    q[i].normalize();
  }
  return q;
}

/// Applies FIR weights w (centred) to column c of a row-major signal; edges are left as is.
std::vector<double> filter(const std::vector<double>& x, int dim, const std::vector<double>& w, double gain) {
  const std::size_t n = x.size() / std::size_t(dim);
  const int h = int(w.size() / 2);
  std::vector<double> y(x.size(), 0.0);
  for (std::size_t i = std::size_t(h); i + std::size_t(h) < n; ++i)
    for (int c = 0; c < dim; ++c) {
      double acc = 0;
      for (int k = -h; k <= h; ++k)
        acc += w[std::size_t(k + h)] * x[(i + std::size_t(k)) * std::size_t(dim) + std::size_t(c)];
      y[i * std::size_t(dim) + std::size_t(c)] = acc * gain;
    }
  return y;
}

}  // namespace

std::size_t gridBytesPerSample(int rotors) {
  // t, omega and its smoothed and differentiated copies, gyro (raw, smoothed, derivative), velocity (raw, smoothed,
  // derivative), quaternion (resampled and its stream copy), force and raw accel, mean and its
  // sorted copy, two selection flags
  return sizeof(double) * std::size_t(1 + 3 * rotors + 9 + 9 + 8 + 6 + 2) + 2;
}

/// The largest gap between consecutive samples of s, and where it starts.
std::pair<double, double> largestGap(const Stream& s) {
  std::pair<double, double> g{0, 0};
  for (std::size_t i = 1; i < s.size(); ++i)
    if (s.t[i] - s.t[i - 1] > g.first) g = {s.t[i] - s.t[i - 1], s.t[i - 1]};
  return g;
}

Error prepareSamples(const FlightLog& log, const PrepareOptions& opt, Samples& out) {
  struct Named {
    const Stream* s;
    const char* name;
  };
  std::vector<Named> required = {
      {&log.rotorSpeed, "rotor speed"}, {&log.gyro, "gyro"}, {&log.velocity, "velocity"}, {&log.attitude, "attitude"}};
  for (const auto& r : required) {
    if (r.s->size() < 2) return {std::string("the log has no ") + r.name + " samples"};
    if (Error e = validateStream(*r.s, r.name)) return e;
  }
  const bool haveAccel = log.accel.size() >= 2;
  if (haveAccel)
    if (Error e = validateStream(log.accel, "accelerometer")) return e;
  Stream rotor = log.rotorSpeed;
  for (double& t : rotor.t) t -= opt.rotorDelayS;
  double t0 = std::max({rotor.t.front(), log.gyro.t.front(), log.velocity.t.front(), log.attitude.t.front()});
  double t1 = std::min({rotor.t.back(), log.gyro.t.back(), log.velocity.t.back(), log.attitude.t.back()});
  if (haveAccel) {
    t0 = std::max(t0, log.accel.t.front());
    t1 = std::min(t1, log.accel.t.back());
  }
  // the grid covers the requested range only (a second beyond it for the filter edges)
  t0 = std::max(t0, opt.t0 - 1.0);
  t1 = std::min(t1, opt.t1 + 1.0);
  if (!(t1 > t0)) return {"the streams do not overlap in time (or not within --t0/--t1)"};
  double rate = opt.rateHz;
  if (rate <= 0) {
    std::vector<double> dts;
    for (std::size_t i = 1; i < log.rotorSpeed.size(); ++i)
      dts.push_back(log.rotorSpeed.t[i] - log.rotorSpeed.t[i - 1]);
    std::nth_element(dts.begin(), dts.begin() + long(dts.size() / 2), dts.end());
    rate = std::clamp(1.0 / dts[dts.size() / 2], 50.0, 1000.0);
  }
  // the grid's length comes from the time span: bounded before anything is allocated
  const double cells = std::floor((t1 - t0) * rate) + 1;
  const double maxCells = double(opt.maxGridBytes / gridBytesPerSample(log.rotorSpeed.dim));
  if (!(cells <= maxCells)) {
    const Named* worst = &required[0];
    for (const auto& r : required)
      if (largestGap(*r.s).first > largestGap(*worst->s).first) worst = &r;
    const auto [gap, at] = largestGap(*worst->s);
    char buf[400];
    std::snprintf(
        buf, sizeof buf,
        "the log spans %.6g s: at %.0f Hz its grid would need %.3g samples (%.0f MiB), beyond the memory limit "
        "of %zu MiB (--max-memory); the largest gap is %.6g s in %s after t = %.6f s (a wrong time stamp?), "
        "use --t0/--t1 or fix the time column",
        t1 - t0, rate, cells, cells * double(gridBytesPerSample(log.rotorSpeed.dim)) / 1048576.0,
        opt.maxGridBytes >> 20, gap, worst->name, at);
    return {buf};
  }
  const std::size_t n = std::size_t(cells);
  if (n < 50) return {"the log is too short: fewer than 50 aligned samples"};
  std::vector<double> tg(n);
  for (std::size_t i = 0; i < n; ++i) tg[i] = t0 + double(i) / rate;
  const int N = log.rotorSpeed.dim;
  const double dt = 1.0 / rate;

  const std::vector<double> omega = resample(rotor, tg), gyro = resample(log.gyro, tg),
                            vel = resample(log.velocity, tg);
  const std::vector<Quaternion<double>> q = resampleQuat(log.attitude, tg);
  const int h = std::max(2, int(std::lround(opt.windowS * rate / 2)));
  if (n < std::size_t(4 * h + 2)) return {"the log is shorter than two smoothing windows"};
  std::vector<double> ws, wd;
  savitzkyGolay(h, ws, wd);
  const std::vector<double> omegaS = filter(omega, N, ws, 1.0), omegaD = filter(omega, N, wd, 1.0 / dt),
                            gyroS = filter(gyro, 3, ws, 1.0), gyroD = filter(gyro, 3, wd, 1.0 / dt),
                            velS = filter(vel, 3, ws, 1.0);
  std::vector<double> force(3 * n), accelRaw;
  if (haveAccel) {
    accelRaw = resample(log.accel, tg);
    force = filter(accelRaw, 3, ws, 1.0);
  } else {  // specific force f = R^T (dv/dt - g e_z)
    const std::vector<double> velD = filter(vel, 3, wd, 1.0 / dt);
    for (std::size_t i = 0; i < n; ++i) {
      const Vector3<double> a(velD[3 * i], velD[3 * i + 1], velD[3 * i + 2] - kGravity<double>);
      const Vector3<double> f = q[i].conjugate() * a;
      for (int c = 0; c < 3; ++c) force[3 * i + std::size_t(c)] = f(c);
    }
  }

  // in-air selection on the mean rotor speed
  std::vector<double> mean(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    for (int r = 0; r < N; ++r) mean[i] += omega[i * std::size_t(N) + std::size_t(r)];
    mean[i] /= N;
  }
  std::vector<double> sorted = mean;
  std::sort(sorted.begin(), sorted.end());
  const double p95 = sorted[std::min(n - 1, std::size_t(0.95 * double(n)))];
  if (!(p95 > 1.0)) return {"the rotors never turn: no in-air segment"};
  std::vector<char> air(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    air[i] = mean[i] > opt.inAirFraction * p95 && tg[i] >= opt.t0 && tg[i] <= opt.t1 && i >= std::size_t(h) &&
             i + std::size_t(h) < n;
  // erode by trimS on both sides of every segment
  const long trim = long(std::lround(opt.trimS * rate));
  std::vector<char> kept(n, 0);
  long runStart = -1;
  for (long i = 0; i <= long(n); ++i) {
    const bool a = i < long(n) && air[std::size_t(i)];
    if (a && runStart < 0) runStart = i;
    if (!a && runStart >= 0) {
      for (long k = runStart + trim; k < i - trim; ++k) kept[std::size_t(k)] = 1;
      runStart = -1;
    }
  }
  long airCount = 0;
  for (char k : kept) airCount += k;
  const double airS = double(airCount) / rate;
  if (airS < opt.minAirS) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "too little flight: %.1f s in the air after trimming (%.1f s needed); check --t0/--t1 or the in-air "
                  "threshold",
                  airS, opt.minAirS);
    return {buf};
  }

  Samples s;
  {  // what the smoothing removed from the raw IMU in the air: its high-frequency noise
    Vector3<double> g2 = Vector3<double>::Zero(), a2 = Vector3<double>::Zero();
    long count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!kept[i]) continue;
      ++count;
      for (int c = 0; c < 3; ++c) {
        const std::size_t k = 3 * i + std::size_t(c);
        g2(c) += (gyro[k] - gyroS[k]) * (gyro[k] - gyroS[k]);
        if (haveAccel) a2(c) += (accelRaw[k] - force[k]) * (accelRaw[k] - force[k]);
      }
    }
    if (count > 0) {
      s.gyroNoise = (g2 / double(count)).cwiseSqrt();
      s.accelNoise = (a2 / double(count)).cwiseSqrt();
    }
  }
  s.rotors = N;
  s.gridHz = rate;
  s.decimation = h;
  s.airSeconds = airS;
  for (std::size_t i = 0; i < n; ++i) {
    if (!kept[i] || (i % std::size_t(h)) != 0) continue;
    s.t.push_back(tg[i]);
    for (int r = 0; r < N; ++r) {
      s.omega.push_back(omegaS[i * std::size_t(N) + std::size_t(r)]);
      s.omegaDot.push_back(omegaD[i * std::size_t(N) + std::size_t(r)]);
    }
    s.flight.push_back(0);
    s.gyro.emplace_back(gyroS[3 * i], gyroS[3 * i + 1], gyroS[3 * i + 2]);
    s.gyroDot.emplace_back(gyroD[3 * i], gyroD[3 * i + 1], gyroD[3 * i + 2]);
    s.specificForce.emplace_back(force[3 * i], force[3 * i + 1], force[3 * i + 2]);
    const Vector3<double> ve(velS[3 * i], velS[3 * i + 1], velS[3 * i + 2]);
    s.vEarth.push_back(ve);
    s.vBody.push_back(q[i].conjugate() * ve);
    s.vHeading.push_back(earthToHeading(ve, yawOf(q[i])));
    s.q.push_back(q[i]);
  }
  out = std::move(s);
  return {};
}

Error appendSamples(Samples& into, const Samples& more) {
  if (into.size() == 0) {
    into = more;
    return {};
  }
  if (more.rotors != into.rotors)
    return {"the logs have different rotor counts (" + std::to_string(into.rotors) + " and " +
            std::to_string(more.rotors) + ")"};
  const int base = into.flights;
  auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(into.t, more.t);
  cat(into.omega, more.omega);
  cat(into.omegaDot, more.omegaDot);
  for (int f : more.flight) into.flight.push_back(base + f);
  cat(into.gyro, more.gyro);
  cat(into.gyroDot, more.gyroDot);
  cat(into.specificForce, more.specificForce);
  cat(into.vBody, more.vBody);
  cat(into.vHeading, more.vHeading);
  cat(into.vEarth, more.vEarth);
  cat(into.q, more.q);
  into.airSeconds += more.airSeconds;
  into.gyroNoise = into.gyroNoise.cwiseMax(more.gyroNoise);
  into.accelNoise = into.accelNoise.cwiseMax(more.accelNoise);
  into.flights = base + more.flights;
  return {};
}

Samples selectFlights(const Samples& s, int flight, bool except) {
  Samples o;
  o.rotors = s.rotors;
  o.gridHz = s.gridHz;
  o.decimation = s.decimation;
  std::vector<int> renumber(std::size_t(std::max(1, s.flights)), -1);
  int next = 0;
  const std::size_t N = std::size_t(s.rotors);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const int f = i < s.flight.size() ? s.flight[i] : 0;
    if ((f == flight) == except) continue;
    int& r = renumber[std::size_t(f)];
    if (r < 0) r = next++;
    o.t.push_back(s.t[i]);
    for (std::size_t k = 0; k < N; ++k) {
      o.omega.push_back(s.omega[i * N + k]);
      o.omegaDot.push_back(i * N + k < s.omegaDot.size() ? s.omegaDot[i * N + k] : 0.0);
    }
    o.flight.push_back(r);
    o.gyro.push_back(s.gyro[i]);
    o.gyroDot.push_back(s.gyroDot[i]);
    o.specificForce.push_back(s.specificForce[i]);
    o.vBody.push_back(s.vBody[i]);
    o.vHeading.push_back(s.vHeading[i]);
    o.vEarth.push_back(s.vEarth[i]);
    o.q.push_back(s.q[i]);
  }
  o.flights = std::max(1, next);
  o.gyroNoise = s.gyroNoise;
  o.accelNoise = s.accelNoise;
  o.airSeconds = s.gridHz > 0 ? double(o.size() * std::size_t(std::max(1, s.decimation))) / s.gridHz : 0;
  return o;
}

}  // namespace mars::identify
