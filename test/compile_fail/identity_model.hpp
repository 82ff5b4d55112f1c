// The rest of a 12-dof process model (F = I, Q = 0) for the block-pattern cases: each case adds
// only the declaration it gets wrong, and predictOnce<Model>() is what must fail to compile.
#pragma once
#include <mars/mars.hpp>
struct IdentityModel {
  using Input = mars::RseInput<double>;
  bool inputFinite(const Input&) const { return true; }
  mars::NavState<double> propagate(const mars::NavState<double>& x, const Input&, double,
                                   Eigen::Matrix<double, 12, 12>* F, Eigen::Matrix<double, 12, 12>* Q) const {
    if (F) F->setIdentity();
    if (Q) Q->setZero();
    return x;
  }
};
template <typename Model> int predictOnce() {
  mars::Ekf<mars::NavState<double>> ekf;
  return int(ekf.predict(Model{}, mars::RseInput<double>{}, 0.01));
}
