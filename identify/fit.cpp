#include "fit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>
#include <ceres/ceres.h>

#include <mars/model/rotor.hpp>

namespace mars::identify {

namespace {

/// Which entry of the stage-1 parameter vector holds which coefficient (-1: not fitted).
struct Layout {
  int a{-1}, l1{-1}, l3{-1}, l2{-1}, l4{-1}, b{-1}, m1{-1}, m3{-1}, m2{-1}, m4{-1}, m5{-1}, jr{-1}, kx{-1}, sx{-1},
      sy{-1}, ba{-1}, cg{-1}, imu{-1};
  int size{0}, flights{1};
  std::vector<std::string> names, units;
  void add(int& slot, const char* name, const char* unit) {
    slot = size++;
    names.emplace_back(name);
    units.emplace_back(unit);
  }
};

Layout makeLayout(const FitOptions& o, int flights) {
  Layout L;
  L.flights = std::max(1, flights);
  L.add(L.a, "a", "N/(rad/s)^2");
  L.add(L.l1, "lambda1", "N s/m/(rad/s)");
  L.add(L.l3, "lambda3", "N s/m/(rad/s)");
  if (o.fullModel) {
    L.add(L.l2, "lambda2", "N s/(rad/s)");
    L.add(L.l4, "lambda4", "N s/(rad/s)");
  }
  L.add(L.b, "b", "N m/(rad/s)^2");
  L.add(L.m1, "mu1", "N s/(rad/s)");
  L.add(L.m3, "mu3", "N s/(rad/s)");
  if (o.fullModel) {
    L.add(L.m2, "mu2", "N m s/(rad/s)");
    L.add(L.m4, "mu4", "N m s/(rad/s)");
  }
  if (o.flappingMoment) L.add(L.m5, "mu5", "N s/(rad/s)");
  if (o.rotorInertia) L.add(L.jr, "rotor_inertia", "kg m^2");
  if (o.fitInertia) {
    L.add(L.sx, "inertia_scale_x", "1");
    L.add(L.sy, "inertia_scale_y", "1");
  }
  if (o.fitArmRatio) L.add(L.kx, "arm_scale_x", "1");
  if (o.accelBias) {
    // x and y only: a z bias trades against a (thrust varies little around hover), and rotor-speed
    // noise and lag would pull the slope a down in exchange for an offset. Its uncertainty is
    // added to a's standard error instead (see fitCoefficients).
    // one x/y pair per flight: a nuisance of each log, the rotor coefficients are shared
    for (int f = 0; f < L.flights; ++f) {
      int x = 0, y = 0;
      const std::string sfx = L.flights > 1 ? "_" + std::to_string(f + 1) : "";
      L.add(x, ("accel_bias_x" + sfx).c_str(), "m/s^2");
      L.add(y, ("accel_bias_y" + sfx).c_str(), "m/s^2");
      if (f == 0) L.ba = x;
    }
  }
  if (o.fitCenterOfMass) {
    int y = 0;
    L.add(L.cg, "com_offset_x", "m");
    L.add(y, "com_offset_y", "m");
  }
  if (o.imuPosition) {
    int y = 0, z = 0;
    L.add(L.imu, "imu_position_x", "m");
    L.add(y, "imu_position_y", "m");
    L.add(z, "imu_position_z", "m");
  }
  return L;
}

template <typename T> T pick(const T* th, int i) { return i >= 0 ? th[i] : T(0); }

template <typename T> RotorCoefficients<T> coefficientsOf(const Layout& L, const T* th) {
  RotorCoefficients<T> c;
  c.a = pick(th, L.a);
  c.lambda1 = pick(th, L.l1);
  c.lambda2 = pick(th, L.l2);
  c.lambda3 = pick(th, L.l3);
  c.lambda4 = pick(th, L.l4);
  c.b = pick(th, L.b);
  c.mu1 = pick(th, L.m1);
  c.mu2 = pick(th, L.m2);
  c.mu3 = pick(th, L.m3);
  c.mu4 = pick(th, L.m4);
  return c;
}

/// Net wrench of the model for one sample, eq. (3), with eq. (1) or eq. (2) per rotor (the
/// library's rotor model, mu5 included), plus the rotors' angular-momentum torque
/// (rotorMomentTorque: the spin-up reaction -eps_i J_r domega_i/dt k_i and the gyroscopic term)
/// when omegaDot is given.
template <typename T>
void netWrench(const RotorCoefficients<T>& coefficients, const VehicleModel& veh, const double* omega,
               const Vector3<double>& v, const Vector3<double>& Omega, bool full, Vector3<T>& F, Vector3<T>& M,
               const Vector3<T>& com = Vector3<T>::Zero(), const double* omegaDot = nullptr, T jr = T(0), T mu5 = T(0),
               T kx = T(1)) {
  RotorCoefficients<T> c = coefficients;
  c.mu5 = mu5;
  F.setZero();
  M.setZero();
  const Vector3<T> vT = v.cast<T>(), wT = Omega.cast<T>();
  for (std::size_t i = 0; i < veh.rotors.size(); ++i) {
    RotorGeometry<T> g = veh.rotors[i].cast<T>();
    g.position.x() *= kx;  // a stretched frame: the x arms differ from the nominal geometry
    g.position -= com;     // CA_i measured from the fitted centre of mass
    const Wrench<T> w = full ? rotorFull(c, g, T(omega[i]), Vector3<T>(vT + wT.cross(g.position)), wT)
                             : rotorNearHover(c, g, T(omega[i]), vT);
    F += w.force;
    M += g.position.cross(w.force) + w.torque;
  }
  if (omegaDot) {  // linear in J_r: the library's torque per unit J_r, times jr
    RotorCoefficients<double> unit;
    unit.rotorInertia = 1;
    const auto n = Eigen::Index(veh.rotors.size());
    const Eigen::Map<const Eigen::VectorXd> w(omega, n), wd(omegaDot, n);
    M += jr * rotorMomentTorque(unit, veh.rotors, w, wd, Omega).cast<T>();
  }
}

/// What an accelerometer at r from the centre of mass senses beyond the centre's specific force:
/// Omega_dot x r + Omega x (Omega x r) (linear in r).
template <typename T> Vector3<T> leverArm(const Vector3<double>& w, const Vector3<double>& wd, const Vector3<T>& r) {
  const Vector3<T> wT = w.cast<T>();
  return Vector3<T>(wd.cast<T>().cross(r) + wT.cross(Vector3<T>(wT.cross(r))));
}

/// I Omega_dot + Omega x I Omega with roll/pitch inertia scales.
template <typename T>
Vector3<T> measuredTorque(const Matrix3<double>& I0, const Vector3<double>& w, const Vector3<double>& wd, T sx, T sy) {
  Matrix3<T> I = I0.cast<T>();
  I.row(0) *= sx;
  I.row(1) *= sy;
  const Vector3<T> wT = w.cast<T>();
  return I * wd.cast<T>() + wT.cross(I * wT);
}

/// Stage-1 residual of one sample: force (3) or torque (3), normalised by the robust scales.
struct WrenchResidual {
  const Layout* L;
  const VehicleModel* veh;
  const Samples* s;
  std::size_t i;
  bool full, torque;
  Vector3<double> sigma;
  const double* scale;  ///< physical value = p * scale
  /// Torque rows divided by the inertia scale: (tau_meas(s) - M)/s = I0 dOmega/dt + (gyroscopic(s) - M)/s, so the
  /// noise of the differentiated gyro stays on the measured side. Undivided, s multiplies that noise and the fit
  /// shrinks s (regression dilution: on the real 5-inch flights the pitch gain came out twice too large).
  /// False only in the linear start, where the residual must be linear in s.
  bool perInertiaScale{true};

  template <typename T> bool operator()(const T* p, T* r) const {
    T th[32];
    for (int k = 0; k < L->size; ++k) th[k] = p[k] * T(scale[k]);
    Vector3<T> F, M;
    const Vector3<T> com = L->cg >= 0 ? Vector3<T>(th[L->cg], th[L->cg + 1], T(0)) : Vector3<T>::Zero();
    const std::size_t o = i * std::size_t(s->rotors);
    netWrench(coefficientsOf(*L, th), *veh, &s->omega[o], s->vBody[i], s->gyro[i], full, F, M, com,
              L->jr >= 0 ? &s->omegaDot[o] : nullptr, L->jr >= 0 ? th[L->jr] : T(0), L->m5 >= 0 ? th[L->m5] : T(0),
              L->kx >= 0 ? th[L->kx] : T(1));
    if (!torque) {
      const int bias = L->ba >= 0 ? L->ba + 2 * (i < s->flight.size() ? s->flight[i] : 0) : -1;
      const Vector3<T> lever =
          L->imu >= 0 ? leverArm(s->gyro[i], s->gyroDot[i], Vector3<T>(th[L->imu], th[L->imu + 1], th[L->imu + 2]))
                      : Vector3<T>::Zero();
      for (int k = 0; k < 3; ++k) {
        const T fk =
            (T(s->specificForce[i](k)) - lever(k) - (bias >= 0 && k < 2 ? th[bias + k] : T(0))) * T(veh->massKg);
        r[k] = (fk - F(k)) / T(sigma(k));
      }
    } else {
      const T one(1);
      const T sx = L->sx >= 0 ? th[L->sx] : one, sy = L->sy >= 0 ? th[L->sy] : one;
      const Vector3<T> tm = measuredTorque(veh->inertia, s->gyro[i], s->gyroDot[i], sx, sy);
      for (int k = 0; k < 3; ++k) r[k] = (tm(k) - M(k)) / T(sigma(k));
      if (perInertiaScale && L->sx >= 0) {
        r[0] /= sx;
        r[1] /= sy;
      }
    }
    return true;
  }
};

/// Gaussian prior on the accelerometer biases (x/y of every flight): r = b_acc / sigma.
struct BiasPrior {
  int first, count;
  const double* scale;
  double sigma;
  template <typename T> bool operator()(T const* const* p, T* r) const {
    for (int k = 0; k < count; ++k) r[k] = p[0][first + k] * T(scale[first + k] / sigma);
    return true;
  }
};

/// The same for Ceres' dynamic-size automatic differentiation (parameter count set at run time).
struct DynamicWrenchResidual {
  WrenchResidual f;
  template <typename T> bool operator()(T const* const* p, T* r) const { return f(p[0], r); }
};

/// Stage-2 residual: unexplained torque = K v_H + tau_b (normalised).
struct CompensationResidual {
  Vector3<double> tauRes, vH, sigma;
  bool diagonal;
  template <typename T> bool operator()(const T* K, const T* tb, T* r) const {
    for (int k = 0; k < 3; ++k) {
      T m = tb[k];
      if (diagonal)
        m += K[k] * T(vH(k));
      else
        for (int j = 0; j < 3; ++j) m += K[3 * k + j] * T(vH(j));
      r[k] = (T(tauRes(k)) - m) / T(sigma(k));
    }
    return true;
  }
};

double robustScale(std::vector<double> r) {
  if (r.empty()) return 1;
  for (double& x : r) x = std::fabs(x);
  std::nth_element(r.begin(), r.begin() + long(r.size() / 2), r.end());
  const double mad = 1.4826 * r[r.size() / 2];
  return mad > 0 ? mad : 1e-12;
}

/// Integrated autocorrelation time of a residual sequence (sum of rho_k while rho_k > 0.05).
double integratedAutocorrelation(const std::vector<double>& r) {
  const std::size_t n = r.size();
  if (n < 20) return 1;
  double mean = 0;
  for (double x : r) mean += x;
  mean /= double(n);
  double c0 = 0;
  for (double x : r) c0 += (x - mean) * (x - mean);
  if (!(c0 > 0)) return 1;
  double tau = 1;
  for (std::size_t k = 1; k < std::min<std::size_t>(n / 4, 100); ++k) {
    double ck = 0;
    for (std::size_t i = k; i < n; ++i) ck += (r[i] - mean) * (r[i - k] - mean);
    const double rho = ck / c0;
    if (rho < 0.05) break;
    tau += 2 * rho;
  }
  return tau;
}

struct Stats {
  double rms{0}, r2{0}, sd{0};
};

/// What the fitted model predicts for one sample: force, rotor-model torque (with J_r), the torque
/// inferred from the motion, and the near-hover torque with the compensation (as the RSE uses it).
struct Prediction {
  Vector3<double> F, M, tauMeas, tauComp;
};
Prediction predictSample(const io::CoefficientSet& cs, double jr, double mu5, double kx, const VehicleModel& veh,
                         const Samples& s, std::size_t i, bool full) {
  Prediction p;
  const std::size_t o = i * std::size_t(s.rotors);
  const bool haveDot = s.omegaDot.size() == s.omega.size();
  netWrench(cs.rotor, veh, &s.omega[o], s.vBody[i], s.gyro[i], full, p.F, p.M, cs.comOffset,
            haveDot && jr != 0 ? &s.omegaDot[o] : nullptr, jr, mu5, kx);
  const Matrix3<double> I = cs.inertia.isZero() ? veh.inertia : cs.inertia;
  p.tauMeas = I * s.gyroDot[i] + s.gyro[i].cross(I * s.gyro[i]);
  RotorCoefficients<double> nh = cs.rotor;
  nh.lambda2 = nh.lambda4 = nh.mu2 = nh.mu4 = 0;
  Vector3<double> Fn, Mn;
  netWrench(nh, veh, &s.omega[o], s.vHeading[i], s.gyro[i], false, Fn, Mn, cs.comOffset, nullptr, 0.0, 0.0, kx);
  p.tauComp = cs.compensation.apply(Mn, s.vHeading[i]);
  return p;
}

constexpr const char* kChannelNames[9] = {"force_x",  "force_y",       "force_z",       "torque_x",     "torque_y",
                                          "torque_z", "torque_x+comp", "torque_y+comp", "torque_z+comp"};
Stats stats(const std::vector<double>& meas, const std::vector<double>& fit) {
  Stats s;
  if (meas.empty()) return s;
  double mean = 0;
  for (double m : meas) mean += m;
  mean /= double(meas.size());
  double ssr = 0, sst = 0;
  for (std::size_t i = 0; i < meas.size(); ++i) {
    ssr += (meas[i] - fit[i]) * (meas[i] - fit[i]);
    sst += (meas[i] - mean) * (meas[i] - mean);
  }
  s.rms = std::sqrt(ssr / double(meas.size()));
  s.sd = std::sqrt(sst / double(meas.size()));
  s.r2 = sst > 0 ? 1 - ssr / sst : 0;
  return s;
}

/// Channel k (kChannelNames) with the statistics of meas against model as its held-out figures.
ChannelFit channelOf(int k, const VehicleModel& veh, const std::vector<double>& meas,
                     const std::vector<double>& model) {
  ChannelFit cf;
  cf.name = kChannelNames[k];
  cf.unit = k < 3 ? "N" : "N m";
  if (veh.perUnitMass) cf.unit += " per kg";
  const Stats st = stats(meas, model);
  cf.rmsTest = st.rms;
  cf.r2Test = st.r2;
  cf.stdTest = st.sd;
  return cf;
}

/// A solve that did not converge or whose cost is not finite is a failure, never a result.
Error solverFailure(const ceres::Solver::Summary& sum, const char* stage) {
  const bool converged = sum.termination_type == ceres::CONVERGENCE || sum.termination_type == ceres::USER_SUCCESS;
  if (converged && sum.IsSolutionUsable() && std::isfinite(sum.final_cost) && std::isfinite(sum.initial_cost))
    return {};
  std::string why = !std::isfinite(sum.initial_cost) || !std::isfinite(sum.final_cost)
                        ? "its cost is not finite (an implausible sample in the log?)"
                    : sum.termination_type == ceres::NO_CONVERGENCE ? "it did not converge within the iteration limit"
                                                                    : "it failed";
  return {std::string("the fit's ") + stage + " " + why + ": " + sum.BriefReport()};
}

}  // namespace

/// Every sample finite and within the readers' plausible magnitudes (Samples may be built by
/// hand, not only by the readers); the first offender is named.
Error checkSamples(const Samples& s) {
  auto bad = [&](std::size_t i, const char* what, double v, double limit) -> Error {
    if (std::isfinite(v) && std::fabs(v) <= limit) return {};
    char buf[200];
    std::snprintf(buf, sizeof buf, "fit sample %zu (t = %.3f s): %s = %g is not finite or beyond %g", i, s.t[i], what,
                  v, limit);
    return {buf};
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    for (int r = 0; r < s.rotors; ++r)
      if (Error e = bad(i, "rotor speed", s.omega[i * std::size_t(s.rotors) + std::size_t(r)], Plausible::rotorSpeed))
        return e;
    for (int k = 0; k < 3; ++k) {
      if (Error e = bad(i, "body rate", s.gyro[i](k), Plausible::bodyRate)) return e;
      if (Error e = bad(i, "angular acceleration", s.gyroDot[i](k), 100 * Plausible::bodyRate / 0.01)) return e;
      if (Error e = bad(i, "specific force", s.specificForce[i](k), Plausible::specificForce)) return e;
      if (Error e = bad(i, "velocity", s.vEarth[i](k), Plausible::velocity)) return e;
    }
  }
  return {};
}

Error fitCoefficients(const Samples& s, const VehicleModel& veh, const FitOptions& opt, FitResult& out) {
  if (int(veh.rotors.size()) != s.rotors)
    return {"the vehicle has " + std::to_string(veh.rotors.size()) + " rotors, the log " + std::to_string(s.rotors)};
  if (Error e = checkSamples(s)) return e;
  if (opt.rotorInertia && s.omegaDot.size() != s.omega.size())
    return {"the samples carry no rotor acceleration (omegaDot): fit without the rotor inertia"};
  int flights = 1;
  for (int f : s.flight) flights = std::max(flights, f + 1);
  const Layout L = makeLayout(opt, flights);
  const std::size_t n = s.size();
  // Held out: every k-th block of about one second (k = 1/holdOut), spread over the whole flight, so
  // that the validation sees every kind of manoeuvre (the last part of a flight is often a calm hover).
  std::vector<char> isTest(n, 0);
  std::vector<std::size_t> trainIdx;
  {
    const double hold = std::clamp(opt.holdOut, 0.0, 0.5);
    const std::size_t block =
        std::max<std::size_t>(1, std::size_t(std::lround(s.gridHz / std::max(1, s.decimation))));  // samples per second
    const std::size_t period = hold > 0 ? std::max<std::size_t>(2, std::size_t(std::lround(1.0 / hold))) : 0;
    for (std::size_t i = 0; i < n; ++i) {
      isTest[i] = period > 0 && (i / block) % period == period - 1;
      if (!isTest[i]) trainIdx.push_back(i);
    }
  }
  const std::size_t nTrain = trainIdx.size();
  if (nTrain < std::size_t(4 * L.size) || nTrain < 40)
    return {"too few samples for the fit (" + std::to_string(nTrain) + " training samples)"};
  FitResult res;
  res.trainSamples = nTrain;
  res.testSamples = n - nTrain;

  // -- initial linear least squares (the model is linear in its coefficients) --
  std::vector<double> unitScale(std::size_t(L.size), 1.0);
  auto residualAt = [&](std::size_t i, const double* p, bool torque, const Vector3<double>& sig, double* r,
                        bool linear = false) {
    WrenchResidual w{&L, &veh, &s, i, opt.fullModel, torque, sig, unitScale.data(), !linear};
    w(p, r);
  };
  const Vector3<double> ones = Vector3<double>::Ones();
  Eigen::MatrixXd J(6 * nTrain, L.size);
  Eigen::VectorXd r0(6 * nTrain);
  {
    std::vector<double> zero(std::size_t(L.size), 0.0), e(std::size_t(L.size), 0.0);
    if (L.kx >= 0) zero[std::size_t(L.kx)] = 1;  // the arm scale multiplies the thrust: held at 1 here
    for (std::size_t j = 0; j < nTrain; ++j) {
      const std::size_t i = trainIdx[j];
      double base[6], col[6];
      residualAt(i, zero.data(), false, ones, base, true);
      residualAt(i, zero.data(), true, ones, base + 3, true);
      for (int k = 0; k < 6; ++k) r0(long(6 * j) + k) = base[k];
      for (int c = 0; c < L.size; ++c) {
        if ((L.cg >= 0 && (c == L.cg || c == L.cg + 1)) || c == L.kx) {  // bilinear (x force): Ceres refines
          for (int k = 0; k < 6; ++k) J(long(6 * j) + k, c) = 0;
          continue;
        }
        e = zero;
        e[std::size_t(c)] = 1;
        residualAt(i, e.data(), false, ones, col, true);
        residualAt(i, e.data(), true, ones, col + 3, true);
        for (int k = 0; k < 6; ++k) J(long(6 * j) + k, c) = col[k] - base[k];
      }
    }
  }
  // channel weights from the scatter of the measured signals, then from the first fit's residuals
  Vector3<double> sigF = ones, sigT = ones;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(L.size);
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::VectorXd wts(6 * nTrain);
    for (std::size_t i = 0; i < nTrain; ++i)
      for (int k = 0; k < 6; ++k) wts(long(6 * i) + k) = 1.0 / (k < 3 ? sigF(k) : sigT(k - 3));
    const long nb = L.ba >= 0 ? 2 * L.flights : 0;  // prior rows: bias / sigma_bias
    Eigen::MatrixXd Jw = Eigen::MatrixXd::Zero(J.rows() + nb, L.size);
    Eigen::VectorXd rw = Eigen::VectorXd::Zero(J.rows() + nb);
    Jw.topRows(J.rows()) = wts.asDiagonal() * J;
    rw.head(J.rows()) = wts.asDiagonal() * r0;
    for (long k = 0; k < nb; ++k) Jw(J.rows() + k, L.ba + k) = 1.0 / opt.accelBiasSigma;
    Eigen::VectorXd colNorm = Jw.colwise().norm().transpose();
    for (int k = 0; k < 2 && L.cg >= 0; ++k) colNorm(L.cg + k) = 1;  // zero columns: offsets start at 0
    if (L.kx >= 0) colNorm(L.kx) = 1;
    for (int c = 0; c < L.size; ++c)
      if (!(colNorm(c) > 0))
        return {"too little excitation: parameter " + L.names[std::size_t(c)] + " has no effect on the data"};
    const Eigen::MatrixXd Jn = Jw * colNorm.cwiseInverse().asDiagonal();
    theta = -(colNorm.cwiseInverse().asDiagonal() * Jn.colPivHouseholderQr().solve(rw));
    const Eigen::VectorXd r = r0 + J * theta;
    for (int k = 0; k < 6; ++k) {
      std::vector<double> ch;
      for (std::size_t i = 0; i < nTrain; ++i) ch.push_back(r(long(6 * i) + k));
      (k < 3 ? sigF(k) : sigT(k - 3)) = robustScale(ch);
    }
  }
  if (L.kx >= 0) theta(L.kx) = 1;
  if (!(theta(L.a) > 0))
    return {"the fit finds no positive thrust coefficient: check rotor speed units and the motor order"};

  // parameter scales: the larger of the value and its linear-fit standard error
  std::vector<double> scale(std::size_t(L.size));
  {
    Eigen::VectorXd wts(6 * nTrain);
    for (std::size_t i = 0; i < nTrain; ++i)
      for (int k = 0; k < 6; ++k) wts(long(6 * i) + k) = 1.0 / (k < 3 ? sigF(k) : sigT(k - 3));
    Eigen::VectorXd colNorm = (wts.asDiagonal() * J).colwise().norm().transpose();
    if (L.ba >= 0)
      for (int k = 0; k < 2 * L.flights; ++k)
        colNorm(L.ba + k) = std::hypot(colNorm(L.ba + k), 1.0 / opt.accelBiasSigma);
    for (int c = 0; c < L.size; ++c) scale[std::size_t(c)] = std::max(std::fabs(theta(c)), 1.0 / colNorm(c));
    for (int k = 0; k < 2 && L.cg >= 0; ++k) scale[std::size_t(L.cg + k)] = 0.01;    // m
    for (int k = 0; k < 3 && L.imu >= 0; ++k) scale[std::size_t(L.imu + k)] = 0.01;  // m
    if (L.kx >= 0) scale[std::size_t(L.kx)] = 1;
  }

  // -- stage 1 in Ceres: Huber loss, bounds --
  std::vector<double> p(std::size_t(L.size));
  for (int c = 0; c < L.size; ++c) p[std::size_t(c)] = theta(c) / scale[std::size_t(c)];
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  for (std::size_t i : trainIdx)
    for (bool torque : {false, true}) {
      auto* cost = new ceres::DynamicAutoDiffCostFunction<DynamicWrenchResidual, 4>(new DynamicWrenchResidual{
          WrenchResidual{&L, &veh, &s, i, opt.fullModel, torque, torque ? sigT : sigF, scale.data()}});
      cost->AddParameterBlock(L.size);
      cost->SetNumResiduals(3);
      problem.AddResidualBlock(cost, new ceres::HuberLoss(opt.huberDelta), p.data());
    }
  if (L.ba >= 0) {
    auto* prior = new ceres::DynamicAutoDiffCostFunction<BiasPrior, 4>(
        new BiasPrior{L.ba, 2 * L.flights, scale.data(), opt.accelBiasSigma});
    prior->AddParameterBlock(L.size);
    prior->SetNumResiduals(2 * L.flights);
    problem.AddResidualBlock(prior, nullptr, p.data());
  }
  problem.SetParameterLowerBound(p.data(), L.a, 0.0);
  problem.SetParameterLowerBound(p.data(), L.b, 0.0);
  problem.SetParameterLowerBound(p.data(), L.l1, 0.0);
  if (L.jr >= 0) problem.SetParameterLowerBound(p.data(), L.jr, 0.0);
  for (int k : {L.sx, L.sy})
    if (k >= 0) {
      problem.SetParameterLowerBound(p.data(), k, 0.1 / scale[std::size_t(k)]);
      problem.SetParameterUpperBound(p.data(), k, 10.0 / scale[std::size_t(k)]);
    }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 100;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.num_threads = 1;
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.min_reciprocal_condition_number = 1e-12;
  co.null_space_rank = 0;
  std::vector<double> C(std::size_t(L.size * L.size)), thetaHat(std::size_t(L.size));
  std::vector<int> held;  // parameter indices held at their null value (or, for the offset, the balance point)
  double inflation = 1;
  // The centre of mass from the hover balance: in quasi-static flight (small rate, angular
  // acceleration and load factor) the rotor torques cancel, sum_i (CA_i - c) x a omega_i^2 k = 0,
  // so c = sum omega_i^2 CA_i / sum omega_i^2 (x, y). Fitted freely, the offset trades against
  // model errors that scale with thrust and leaves a constant hover torque.
  if (L.cg >= 0 && opt.comFromHoverBalance) {
    Vector3<double> num = Vector3<double>::Zero();
    double den = 0;
    std::size_t count = 0;
    for (std::size_t i : trainIdx) {
      if (s.gyro[i].norm() > 0.3 || s.gyroDot[i].norm() > 3.0 ||
          std::fabs(s.specificForce[i].norm() - kGravity<double>) > 1.5)
        continue;
      for (int r = 0; r < s.rotors; ++r) {
        const double w2 =
            s.omega[i * std::size_t(s.rotors) + std::size_t(r)] * s.omega[i * std::size_t(s.rotors) + std::size_t(r)];
        num += w2 * veh.rotors[std::size_t(r)].position;
        den += w2;
      }
      ++count;
    }
    if (count >= 20 && den > 0) {
      const Vector3<double> c = num / den;
      p[std::size_t(L.cg)] = c.x() / scale[std::size_t(L.cg)];
      p[std::size_t(L.cg + 1)] = c.y() / scale[std::size_t(L.cg + 1)];
      held.push_back(L.cg);
      held.push_back(L.cg + 1);
      problem.SetManifold(p.data(), new ceres::SubsetManifold(L.size, held));
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "centre-of-mass offset from the hover balance of %zu quasi-static samples: (%.4f, %.4f) m", count,
                    c.x(), c.y());
      res.notes.push_back(buf);
    } else {
      res.warnings.push_back(
          "fewer than 20 quasi-static samples for the hover balance: the centre-of-mass offset is fitted");
    }
  }
  // Solve, then hold what the data cannot determine at its null value and solve again (at most
  // once more per holdable parameter): a weak lambda1 or inertia scale is a warning, not a failure.
  for (int pass = 0;; ++pass) {
    ceres::Solver::Summary sum;
    ceres::Solve(so, &problem, &sum);
    res.solverReport +=
        "stage 1 (rotor model" + std::string(pass ? ", weak coefficients held" : "") + "): " + sum.BriefReport() + "\n";
    if (Error e = solverFailure(sum, "stage 1 (rotor model)")) return e;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks = {{p.data(), p.data()}};
    if (!cov.Compute(blocks, &problem))
      return {
          "too little excitation for a well-conditioned fit: the information matrix of the rotor coefficients is "
          "rank deficient (fly forward and sideways, climb and yaw; or fit fewer coefficients)"};
    cov.GetCovarianceBlock(p.data(), p.data(), C.data());
    for (int c = 0; c < L.size; ++c) thetaHat[std::size_t(c)] = p[std::size_t(c)] * scale[std::size_t(c)];
    // residual autocorrelation -> covariance inflation
    inflation = 1;
    {
      std::vector<std::vector<double>> ch(6);
      for (std::size_t i : trainIdx) {
        double r[6];
        residualAt(i, thetaHat.data(), false, sigF, r);
        residualAt(i, thetaHat.data(), true, sigT, r + 3);
        for (int k = 0; k < 6; ++k) ch[std::size_t(k)].push_back(r[k]);
      }
      for (const auto& c : ch) inflation = std::max(inflation, integratedAutocorrelation(c));
    }
    auto relError = [&](int c) {
      return std::sqrt(std::max(0.0, C[std::size_t(c * L.size + c)] * inflation)) * scale[std::size_t(c)] /
             std::max(std::fabs(thetaHat[std::size_t(c)]), 1e-300);
    };
    {
      const double rel = relError(L.a);
      if (rel > 0.05) {
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "too little excitation: a = %.4g has a relative standard error of %.0f%% (limit 5%%); the thrust "
                      "is not determined (climb and descend, change the thrust)",
                      thetaHat[std::size_t(L.a)], 100 * rel);
        return {buf};
      }
    }
    // A model term the data cannot tell from zero (within 2 standard errors) is held there: the
    // simpler model predicts other flights better than a fitted noise term. A scale of the nominal
    // vehicle (inertia, arm length) is a property that surely differs from 1: it is held at 1 only
    // when the data do not determine it (relative standard error above 50%).
    struct Holdable {
      int index;
      double nullValue;
      const char* hint;
      bool scaleFactor{false};
    };
    std::vector<int> add;
    for (const Holdable& h :
         {Holdable{L.l1, 0.0, "forward/sideways speed"}, Holdable{L.l2, 0.0, "rolls and pitches"},
          Holdable{L.l3, 0.0, "forward/sideways speed"}, Holdable{L.l4, 0.0, "rolls and pitches"},
          Holdable{L.m1, 0.0, "forward/sideways speed"}, Holdable{L.m2, 0.0, "rolls and pitches"},
          Holdable{L.m3, 0.0, "forward/sideways speed"}, Holdable{L.m4, 0.0, "rolls and pitches"},
          Holdable{L.m5, 0.0, "forward/sideways speed"}, Holdable{L.jr, 0.0, "yaw steps"},
          Holdable{L.sx, 1.0, "rolls", true}, Holdable{L.sy, 1.0, "pitches", true},
          Holdable{L.kx, 1.0, "pitches and rolls", true}, Holdable{L.imu, 0.0, "yaw and roll/pitch steps"},
          Holdable{L.imu >= 0 ? L.imu + 1 : -1, 0.0, "yaw and roll/pitch steps"},
          Holdable{L.imu >= 0 ? L.imu + 2 : -1, 0.0, "rolls and pitches"}}) {
      if (h.index < 0 || std::find(held.begin(), held.end(), h.index) != held.end()) continue;
      const double value = thetaHat[std::size_t(h.index)];
      const double se = relError(h.index) * std::max(std::fabs(value), 1e-300);
      if (h.scaleFactor ? !(se > 0.5 * std::fabs(value)) : !(std::fabs(value - h.nullValue) < se)) continue;
      // A scale factor's null value is the nominal vehicle, itself a guess (scalePriorSigma): a weak
      // estimate is combined with it (inverse-variance weights), not discarded for it.
      const double sp = opt.scalePriorSigma;
      const double heldAt = h.scaleFactor && sp > 0 && se > 0
                                ? (value / (se * se) + h.nullValue / (sp * sp)) / (1 / (se * se) + 1 / (sp * sp))
                                : h.nullValue;
      char buf[400];
      std::snprintf(buf, sizeof buf, "%s = %.4g +- %.2g is %s: %s at %.4g%s (fly %s to determine it)",
                    L.names[std::size_t(h.index)].c_str(), value, se,
                    h.scaleFactor ? "not determined (relative standard error above 50%)" : "not distinguishable from 0",
                    opt.allowWeak ? "kept (--allow-weak)" : "held", opt.allowWeak ? value : heldAt,
                    h.scaleFactor && !opt.allowWeak ? ", its weighted mean with the nominal 1" : "", h.hint);
      res.warnings.push_back(buf);
      if (opt.allowWeak) continue;
      p[std::size_t(h.index)] = heldAt / scale[std::size_t(h.index)];
      add.push_back(h.index);
    }
    if (add.empty()) break;
    held.insert(held.end(), add.begin(), add.end());
    problem.SetManifold(p.data(), new ceres::SubsetManifold(L.size, held));
  }
  res.inflation = inflation;

  const RotorCoefficients<double> rc = coefficientsOf(L, thetaHat.data());
  const Vector3<double> comHat = L.cg >= 0
                                     ? Vector3<double>(thetaHat[std::size_t(L.cg)], thetaHat[std::size_t(L.cg + 1)], 0)
                                     : Vector3<double>::Zero();
  const double jrHat = L.jr >= 0 ? thetaHat[std::size_t(L.jr)] : 0.0;

  const double kxHat = L.kx >= 0 ? thetaHat[std::size_t(L.kx)] : 1.0;
  const Vector3<double> imuHat = L.imu >= 0
                                     ? Vector3<double>(thetaHat[std::size_t(L.imu)], thetaHat[std::size_t(L.imu + 1)],
                                                       thetaHat[std::size_t(L.imu + 2)])
                                     : Vector3<double>::Zero();
  auto accelBiasOf = [&](std::size_t i) {
    if (L.ba < 0) return Vector3<double>::Zero().eval();
    const std::size_t b = std::size_t(L.ba + 2 * (i < s.flight.size() ? s.flight[i] : 0));
    return Vector3<double>(thetaHat[b], thetaHat[b + 1], 0);
  };
  const double sxHat = L.sx >= 0 ? thetaHat[std::size_t(L.sx)] : 1.0,
               syHat = L.sy >= 0 ? thetaHat[std::size_t(L.sy)] : 1.0;
  for (int c = 0; c < L.size; ++c) {
    FitParameter fp;
    fp.name = L.names[std::size_t(c)];
    fp.unit = L.units[std::size_t(c)];
    fp.value = thetaHat[std::size_t(c)];
    fp.fitted = std::find(held.begin(), held.end(), c) == held.end();
    fp.stdError =
        fp.fitted ? std::sqrt(std::max(0.0, C[std::size_t(c * L.size + c)] * inflation)) * scale[std::size_t(c)] : 0.0;
    if (veh.perUnitMass && fp.unit != "1" && fp.unit != "m/s^2" && fp.unit != "m") fp.unit += " per kg";
    if (c == L.a && opt.accelBias) {  // an unknown accelerometer z bias of accelBiasSigma scales a
      double fz = 0;
      for (std::size_t i : trainIdx) fz += s.specificForce[i].z();
      fz = std::fabs(fz / double(nTrain));
      if (fz > 0) fp.stdError = std::hypot(fp.stdError, fp.value * opt.accelBiasSigma / fz);
    }
    res.parameters.push_back(fp);
  }

  // -- stage 2: compensation of the torque the near-hover model leaves unexplained --
  RotorCoefficients<double> nh = rc;
  nh.lambda2 = nh.lambda4 = nh.mu2 = nh.mu4 = 0;
  Matrix3<double> Ihat = veh.inertia;
  Ihat.row(0) *= sxHat;
  Ihat.row(1) *= syHat;
  auto tauMeas = [&](std::size_t i) {
    return measuredTorque<double>(veh.inertia, s.gyro[i], s.gyroDot[i], sxHat, syHat);
  };
  // Stage 2 compensates what the resilient estimator's own torque model leaves: with the full
  // model (its default, RseParams::fullRotorModel) eq. (1) with mu5 and the rotor-momentum torque
  // at the body-frame velocity and rate; with --model near-hover eq. (2) with them. Fitted to
  // what eq. (2) alone leaves and applied on top of eq. (1), K_cp and tau_b counted the hub
  // velocities, mu5 and J_r twice (okt25's file: tau_b_y 0.054 N m/kg, 16 rad/s^2 of pitch).
  auto tauNh = [&](std::size_t i) {
    Vector3<double> F, M;
    const std::size_t o = i * std::size_t(s.rotors);
    const double* wd = L.jr >= 0 ? &s.omegaDot[o] : nullptr;
    const double m5 = L.m5 >= 0 ? thetaHat[std::size_t(L.m5)] : 0.0;
    if (opt.fullModel)
      netWrench(rc, veh, &s.omega[o], s.vBody[i], s.gyro[i], true, F, M, comHat, wd, jrHat, m5, kxHat);
    else
      netWrench(nh, veh, &s.omega[o], s.vHeading[i], s.gyro[i], false, F, M, comHat, wd, jrHat, m5, kxHat);
    return M;
  };
  Vector3<double> sigC;
  {
    std::vector<std::vector<double>> ch(3);
    for (std::size_t i : trainIdx) {
      const Vector3<double> d = tauMeas(i) - tauNh(i);
      for (int k = 0; k < 3; ++k) ch[std::size_t(k)].push_back(d(k));
    }
    for (int k = 0; k < 3; ++k) sigC(k) = robustScale(ch[std::size_t(k)]);
  }
  const int nK = opt.diagonalKcp ? 3 : 9;
  std::vector<double> K(std::size_t(nK), 0.0), tb(3, 0.0);
  ceres::Problem problem2(po);
  for (std::size_t i : trainIdx) {
    CompensationResidual* f = new CompensationResidual{tauMeas(i) - tauNh(i), s.vHeading[i], sigC, opt.diagonalKcp};
    ceres::CostFunction* cost =
        opt.diagonalKcp
            ? static_cast<ceres::CostFunction*>(new ceres::AutoDiffCostFunction<CompensationResidual, 3, 3, 3>(f))
            : static_cast<ceres::CostFunction*>(new ceres::AutoDiffCostFunction<CompensationResidual, 3, 9, 3>(f));
    problem2.AddResidualBlock(cost, new ceres::HuberLoss(opt.huberDelta), K.data(), tb.data());
  }
  // As in stage 1, a term the data cannot tell from zero (within one standard error) is held
  // there and the rest solved again: a compensation of noise is a torque bias in the estimator.
  const char* ax = "xyz";
  std::vector<int> heldK, heldT;
  std::vector<double> CK(std::size_t(nK * nK), 0.0), CT(9, 0.0);
  double inflation2 = 1;
  for (int pass = 0;; ++pass) {
    ceres::Solver::Summary sum2;
    ceres::Solve(so, &problem2, &sum2);
    res.solverReport +=
        "stage 2 (compensation" + std::string(pass ? ", weak terms held" : "") + "): " + sum2.BriefReport() + "\n";
    if (Error e = solverFailure(sum2, "stage 2 (compensation)")) return e;
    ceres::Covariance cov2(co);
    std::vector<std::pair<const double*, const double*>> b2 = {{K.data(), K.data()}, {tb.data(), tb.data()}};
    std::fill(CK.begin(), CK.end(), 0.0);
    std::fill(CT.begin(), CT.end(), 0.0);
    inflation2 = 1;
    if (!cov2.Compute(b2, &problem2)) {
      res.warnings.push_back("compensation: velocity range too small for K_cp standard errors (rank deficient)");
      break;
    }
    cov2.GetCovarianceBlock(K.data(), K.data(), CK.data());
    cov2.GetCovarianceBlock(tb.data(), tb.data(), CT.data());
    std::vector<std::vector<double>> ch(3);
    for (std::size_t i : trainIdx) {
      double r[3];
      CompensationResidual{tauMeas(i) - tauNh(i), s.vHeading[i], sigC, opt.diagonalKcp}(K.data(), tb.data(), r);
      for (int k = 0; k < 3; ++k) ch[std::size_t(k)].push_back(r[k]);
    }
    for (const auto& c : ch) inflation2 = std::max(inflation2, integratedAutocorrelation(c));
    if (opt.allowWeak) break;
    bool more = false;
    auto hold = [&](std::vector<double>& v, std::vector<int>& held, const std::vector<double>& C, int n, int k,
                    const std::string& name) {
      if (std::find(held.begin(), held.end(), k) != held.end()) return;
      const double se = std::sqrt(std::max(0.0, C[std::size_t(k * n + k)] * inflation2));
      if (!(std::fabs(v[std::size_t(k)]) < se)) return;
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s = %.3g +- %.2g is not distinguishable from 0: held at 0", name.c_str(),
                    v[std::size_t(k)], se);
      res.notes.push_back(buf);
      v[std::size_t(k)] = 0;
      held.push_back(k);
      more = true;
    };
    for (int k = 0; k < nK; ++k)
      hold(K, heldK, CK, nK, k,
           opt.diagonalKcp ? std::string("Kcp_") + ax[k] : std::string("Kcp_") + ax[k / 3] + ax[k % 3]);
    for (int k = 0; k < 3; ++k) hold(tb, heldT, CT, 3, k, std::string("tau_b_") + ax[k]);
    if (!more) break;
    auto fix = [&](std::vector<double>& v, const std::vector<int>& held) {
      if (held.empty()) return;
      if (held.size() == v.size())
        problem2.SetParameterBlockConstant(v.data());
      else
        problem2.SetManifold(v.data(), new ceres::SubsetManifold(int(v.size()), held));
    };
    fix(K, heldK);
    fix(tb, heldT);
  }
  TorqueCompensation<double> comp;
  if (opt.diagonalKcp)
    comp.Kcp = Vector3<double>(K[0], K[1], K[2]).asDiagonal();
  else
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) comp.Kcp(r, c) = K[std::size_t(3 * r + c)];
  comp.tauB = Vector3<double>(tb[0], tb[1], tb[2]);
  for (int k = 0; k < nK; ++k) {
    FitParameter fp;
    fp.name = opt.diagonalKcp ? std::string("Kcp_") + ax[k] : std::string("Kcp_") + ax[k / 3] + ax[k % 3];
    fp.unit = veh.perUnitMass ? "N m/(m/s) per kg" : "N m/(m/s)";
    fp.value = K[std::size_t(k)];
    fp.fitted = std::find(heldK.begin(), heldK.end(), k) == heldK.end();
    fp.stdError = fp.fitted ? std::sqrt(std::max(0.0, CK[std::size_t(k * nK + k)] * inflation2)) : 0.0;
    res.parameters.push_back(fp);
  }
  for (int k = 0; k < 3; ++k) {
    FitParameter fp;
    fp.name = std::string("tau_b_") + ax[k];
    fp.unit = veh.perUnitMass ? "N m per kg" : "N m";
    fp.value = tb[std::size_t(k)];
    fp.fitted = std::find(heldT.begin(), heldT.end(), k) == heldT.end();
    fp.stdError = fp.fitted ? std::sqrt(std::max(0.0, CT[std::size_t(4 * k)] * inflation2)) : 0.0;
    res.parameters.push_back(fp);
  }

  io::CoefficientSet& cs = res.coefficients;
  cs.model = opt.fullModel ? "full" : "near-hover";
  cs.perUnitMass = veh.perUnitMass;
  cs.massKg = veh.massKg;
  cs.inertia = Ihat;
  cs.rotor = rc;
  cs.compensation = comp;
  cs.comOffset = comHat;
  cs.imuPosition = imuHat;
  cs.hasImuPosition = L.imu >= 0;
  res.rotorInertia = jrHat;
  res.mu5 = L.m5 >= 0 ? thetaHat[std::size_t(L.m5)] : 0.0;
  res.armScaleX = L.kx >= 0 ? thetaHat[std::size_t(L.kx)] : 1.0;
  cs.rotor.mu5 = res.mu5;
  cs.rotors.clear();
  for (const auto& g : veh.rotors) {  // the geometry the fit used: the nominal one with the fitted arm scale
    RotorGeometry<double> r = g;
    r.position.x() *= res.armScaleX;
    cs.rotors.push_back(r);
  }
  cs.rotor.rotorInertia = jrHat;
  cs.gyroNoise = s.gyroNoise;
  cs.accelNoise = s.accelNoise;
  res.accelBias = accelBiasOf(0);

  // -- training and held-out evaluation, the plotted series --
  std::vector<std::vector<double>> measTr(9), fitTr(9), measTe(9), fitTe(9), residualAll(6), residualTest(6);
  for (std::size_t i = 0; i < n; ++i) {
    const Prediction pr = predictSample(cs, jrHat, res.mu5, res.armScaleX, veh, s, i, opt.fullModel);
    const Vector3<double> fm =
        (s.specificForce[i] - leverArm(s.gyro[i], s.gyroDot[i], imuHat) - accelBiasOf(i)) * veh.massKg;
    const bool test = isTest[i] != 0;
    for (int k = 0; k < 3; ++k) {
      residualAll[std::size_t(k)].push_back(fm(k) - pr.F(k));
      residualAll[std::size_t(3 + k)].push_back(pr.tauMeas(k) - pr.M(k));
      if (test) {
        residualTest[std::size_t(k)].push_back(fm(k) - pr.F(k));
        residualTest[std::size_t(3 + k)].push_back(pr.tauMeas(k) - pr.M(k));
      }
    }
    auto& mv = test ? measTe : measTr;
    auto& fv = test ? fitTe : fitTr;
    for (int k = 0; k < 3; ++k) {
      mv[std::size_t(k)].push_back(fm(k));
      fv[std::size_t(k)].push_back(pr.F(k));
      mv[std::size_t(3 + k)].push_back(pr.tauMeas(k));
      fv[std::size_t(3 + k)].push_back(pr.M(k));
      mv[std::size_t(6 + k)].push_back(pr.tauMeas(k));
      fv[std::size_t(6 + k)].push_back(pr.tauComp(k));
    }
    FitSeriesRow row;
    row.t = s.t[i];
    row.test = test;
    row.thrustMeas = -fm.z();
    row.thrustFit = -pr.F.z();
    row.torqueMeas = pr.tauMeas;
    row.torqueFit = pr.M;
    row.torqueComp = pr.tauComp;
    res.series.push_back(row);
  }
  for (int k = 0; k < 9; ++k) {
    ChannelFit cf = channelOf(k, veh, measTe[std::size_t(k)], fitTe[std::size_t(k)]);
    const Stats tr = stats(measTr[std::size_t(k)], fitTr[std::size_t(k)]);
    cf.rmsTrain = tr.rms;
    cf.r2Train = tr.r2;
    res.channels.push_back(cf);
  }

  // -- the model error as white-noise densities (io::applyModelError: the resilient estimator's process noise):
  //    RMS x sqrt(tau_int dt), tau_int the residual's integrated autocorrelation time in samples, dt the sample
  //    spacing; per unit mass and inertia. The larger of the in-sample and the held-out figure: what the fit
  //    did not see is what a flight will show (several logs: mars-identify scales it to the cross-flight RMS) --
  {
    std::vector<double> dts;
    for (std::size_t i = 1; i < n; ++i) {
      const bool sameFlight = s.flight.size() != n || s.flight[i] == s.flight[i - 1];
      if (sameFlight && s.t[i] > s.t[i - 1]) dts.push_back(s.t[i] - s.t[i - 1]);
    }
    if (!dts.empty()) {
      std::nth_element(dts.begin(), dts.begin() + long(dts.size() / 2), dts.end());
      const double dt = dts[dts.size() / 2];
      auto rmsOf = [](const std::vector<double>& r) {
        if (r.size() < 20) return 0.0;
        double ss = 0;
        for (double x : r) ss += x * x;
        return std::sqrt(ss / double(r.size()));
      };
      auto densityOf = [dt, &rmsOf](const std::vector<double>& r) {
        return r.size() < 20 ? 0.0 : rmsOf(r) * std::sqrt(integratedAutocorrelation(r) * dt);
      };
      for (int k = 0; k < 6; ++k) {
        const double density =
            std::max(densityOf(residualAll[std::size_t(k)]), densityOf(residualTest[std::size_t(k)]));
        if (k < 3) {
          cs.accelerationDensity(k) = density / veh.massKg;
          cs.specificForceRms(k) =
              std::max(rmsOf(residualAll[std::size_t(k)]), rmsOf(residualTest[std::size_t(k)])) / veh.massKg;
        } else
          cs.angularAccelerationDensity(k - 3) = density / std::max(cs.inertia(k - 3, k - 3), 1e-12);
      }
    }
  }

  // -- a weak b is kept (it is still the best estimate of the yaw torque) and reported --
  if (const FitParameter* fp = res.find("b")) {
    const double rel = fp->stdError / std::max(std::fabs(fp->value), 1e-300);
    if (rel > 0.25) {
      char buf[320];
      std::snprintf(
          buf, sizeof buf,
          "b = %.4g has a relative standard error of %.0f%% (limit 25%%): the yaw torque is poorly determined "
          "(fly yaw changes)",
          fp->value, 100 * rel);
      res.warnings.push_back(buf);
    }
  }
  // -- usable: the thrust must be explained on the samples it was not fitted on (or, with none held out, on the
  //    training samples) to within maxThrustRmsFraction of the mean thrust. Not R^2: a held-out second of calm
  //    hover has almost no thrust variance, and its R^2 says nothing about the fit. --
  {
    const ChannelFit& fz = res.channels[2];
    double meanThrust = 0;
    for (std::size_t i = 0; i < n; ++i) meanThrust += std::fabs(res.series[i].thrustMeas);
    meanThrust /= double(std::max<std::size_t>(1, n));
    const bool held = res.testSamples > 0;
    const double rms = held ? fz.rmsTest : fz.rmsTrain;
    if (!(rms <= opt.maxThrustRmsFraction * meanThrust)) {
      char buf[320];
      std::snprintf(
          buf, sizeof buf,
          "too little excitation or a wrong model: the %s thrust RMS error is %.3g, %.0f%% of the mean thrust "
          "(a usable fit needs at most %.0f%%); check the rotor-speed units and the motor order, or fly a richer "
          "manoeuvre (climbs and descents, forward/sideways speed, yaw changes)",
          held ? "held-out" : "training", rms, 100 * rms / std::max(meanThrust, 1e-300),
          100 * opt.maxThrustRmsFraction);
      if (!opt.allowWeak) return {buf};
      res.warnings.push_back(buf);
    }
  }
  out = std::move(res);
  return {};
}

std::vector<ChannelFit> scoreFit(const FitResult& fit, const Samples& s, const VehicleModel& veh,
                                 const FitOptions& opt) {
  std::vector<ChannelFit> out;
  if (int(veh.rotors.size()) != s.rotors || s.size() == 0) return out;
  int flights = 1;
  for (int f : s.flight) flights = std::max(flights, f + 1);
  const Vector3<double> imu = fit.coefficients.imuPosition;
  std::vector<Prediction> pr(s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    pr[i] = predictSample(fit.coefficients, fit.rotorInertia, fit.mu5, fit.armScaleX, veh, s, i, opt.fullModel);
  // per-flight x/y accelerometer bias (nuisance): the mean force residual
  std::vector<Vector3<double>> bias(std::size_t(flights), Vector3<double>::Zero());
  std::vector<double> count(std::size_t(flights), 0.0);
  if (opt.accelBias) {
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::size_t f = std::size_t(i < s.flight.size() ? s.flight[i] : 0);
      bias[f] += s.specificForce[i] - leverArm(s.gyro[i], s.gyroDot[i], imu) - pr[i].F / veh.massKg;
      count[f] += 1;
    }
    for (std::size_t f = 0; f < bias.size(); ++f) {
      bias[f] /= std::max(1.0, count[f]);
      bias[f].z() = 0;
    }
  }
  std::vector<std::vector<double>> meas(9), model(9);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const std::size_t f = std::size_t(i < s.flight.size() ? s.flight[i] : 0);
    const Vector3<double> fm = (s.specificForce[i] - leverArm(s.gyro[i], s.gyroDot[i], imu) - bias[f]) * veh.massKg;
    for (int k = 0; k < 3; ++k) {
      meas[std::size_t(k)].push_back(fm(k));
      model[std::size_t(k)].push_back(pr[i].F(k));
      meas[std::size_t(3 + k)].push_back(pr[i].tauMeas(k));
      model[std::size_t(3 + k)].push_back(pr[i].M(k));
      meas[std::size_t(6 + k)].push_back(pr[i].tauMeas(k));
      model[std::size_t(6 + k)].push_back(pr[i].tauComp(k));
    }
  }
  for (int k = 0; k < 9; ++k) out.push_back(channelOf(k, veh, meas[std::size_t(k)], model[std::size_t(k)]));
  return out;
}

}  // namespace mars::identify
