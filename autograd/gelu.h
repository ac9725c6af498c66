// GELU and its slope as Eigen array expressions, shared by gelu() and gelu_dropout() so that both
// compute the same bits. Each takes the transcendental already applied (erf or tanh), so a caller
// needing both the value and the slope evaluates it once.
//   erf:  gelu = 0.5 x (1 + e),  e = erf(x / sqrt 2);  slope = 0.5 (1 + e) + x phi(x)
//   tanh: gelu = 0.5 x (1 + th), th = tanh(u), u = sqrt(2/pi) (x + 0.044715 x^3);
//         slope = 0.5 (1 + th) + 0.5 x (1 - th^2) sqrt(2/pi) (1 + 3 0.044715 x^2)
#pragma once
#include <unsupported/Eigen/SpecialFunctions>

namespace tddm::ag::gelu_form {

template <class A> auto erf_arg(const A& x) { return x * typename A::Scalar(0.7071067811865476); }
template <class A, class E> auto erf_value(const A& x, const E& e) {
  using T = typename A::Scalar;
  return T(0.5) * x * (T(1) + e);
}
template <class A, class E> auto erf_slope(const A& x, const E& e) {
  using T = typename A::Scalar;
  return T(0.5) * (T(1) + e) + x * T(0.3989422804014327) * (T(-0.5) * x * x).exp();
}

template <class A> auto tanh_arg(const A& x) {
  using T = typename A::Scalar;
  return T(0.7978845608028654) * (x + T(0.044715) * x * x * x);
}
template <class A, class H> auto tanh_value(const A& x, const H& th) {
  using T = typename A::Scalar;
  return T(0.5) * x * (T(1) + th);
}
template <class A, class H> auto tanh_slope(const A& x, const H& th) {
  using T = typename A::Scalar;
  return T(0.5) * (T(1) + th) + T(0.5) * x * (T(1) - th * th) * T(0.7978845608028654) * (T(1) + T(3 * 0.044715) * x * x);
}

}  // namespace tddm::ag::gelu_form
