#pragma once
// Shared GoogleTest helpers: the Scalar types every component is tested with, and tolerances.
#include <gtest/gtest.h>

namespace mars::test {
using Scalars = ::testing::Types<float, double>;

/// A relative tolerance suited to the scalar type: loose for float, tight for double.
template <typename Scalar> constexpr Scalar tol(double forDouble, double forFloat) {
  return Scalar(sizeof(Scalar) == sizeof(float) ? forFloat : forDouble);
}
}  // namespace mars::test
