// One sample of a reference trajectory: y_d(t) and its first two derivatives (Assumption 2).
#pragma once

#include "firmware/control/types.hpp"

namespace wmr::control {

struct ReferenceSample {
  Vec2 position_m = Vec2::Zero();         // y_d
  Vec2 velocity_mps = Vec2::Zero();       // y_d'
  Vec2 acceleration_mps2 = Vec2::Zero();  // y_d''
};

}  // namespace wmr::control
