// What the controller measures (Assumption 1): the look-ahead output y (Eq. 49) and the heading phi.
// Never velocities.
#pragma once

#include <cmath>

#include "firmware/control/types.hpp"

namespace wmr::control {

struct Measurement {
  Vec2 y_m = Vec2::Zero();  // y = h(q), Eq. 49
  double phi_rad = 0.0;     // heading (enters only through B2(q)^{-1})

  [[nodiscard]] bool finite() const { return y_m.allFinite() && std::isfinite(phi_rad); }
};

}  // namespace wmr::control
