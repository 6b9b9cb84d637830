// Adaptive estimate of the bound on the uncertain nonlinearities, shared by SOFBC and OFBC:
//   ||xi|| <= rho = G(yr', yr'') theta,  G = [1, ||yr'||, ||yr'||^2, ||yr''||]   (below Eq. 16)
//   rho_hat = G theta_hat                                                           (Eq. 17)
//   theta_hat' = Gamma G^T ||r1 + r2|| - Gamma sigma (theta_hat - theta0)          (Eq. 18, sigma-modification)
#pragma once

#include "firmware/control/types.hpp"

namespace wmr::control {

struct AdaptiveBoundGains {
  Vec4 gamma = Vec4{1.0, 1.0, 0.25, 1.0};          // Gamma (diagonal), Section 4.2
  Vec4 sigma = Vec4::Constant(0.005);              // sigma (diagonal), Section 4.2
  Vec4 theta0 = Vec4::Zero();                      // a-priori estimate theta0
  Vec4 theta_hat_init = Vec4{1.0, 0.0, 0.0, 0.0};  // theta_hat(0), Section 4.2

  // Section 4.3.1: "for both controllers" in the comparison scenarios.
  static AdaptiveBoundGains paper_comparison() {
    AdaptiveBoundGains g;
    g.gamma = 0.1 * Vec4{1.0, 1.0, 0.1, 1.0};
    g.sigma = Vec4::Constant(0.001);
    return g;
  }
};

// G(yr', yr'') of Eq. 16.
[[nodiscard]] inline Vec4 bound_regressor(const Vec2& yr_dot, const Vec2& yr_ddot) {
  const double n = yr_dot.norm();
  return Vec4{1.0, n, n * n, yr_ddot.norm()};
}

// theta_hat' of Eq. 18 for the (estimated) filtered error r1 + r2.
// theta_hat' of Eq. 18 with ||r1 + r2|| already computed (r_sum_norm = r_sum.norm()).
[[nodiscard]] inline Vec4 theta_hat_rate_from_norm(const AdaptiveBoundGains& g, const Vec4& theta_hat,
                                                   const Vec4& regressor, double r_sum_norm) {
  return g.gamma.cwiseProduct(regressor * r_sum_norm - g.sigma.cwiseProduct(theta_hat - g.theta0));
}

[[nodiscard]] inline Vec4 theta_hat_rate(const AdaptiveBoundGains& g, const Vec4& theta_hat, const Vec4& regressor,
                                         const Vec2& r_sum) {
  return theta_hat_rate_from_norm(g, theta_hat, regressor, r_sum.norm());
}

}  // namespace wmr::control
