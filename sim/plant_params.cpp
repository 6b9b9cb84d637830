#include "sim/plant_params.hpp"

namespace wmr::sim {

PlantParams with_mismatch(const PlantParams& p, double pct) {
  const double f = 1.0 + pct / 100.0;
  PlantParams q = p;
  q.platform_mass_kg *= f;
  q.wheel_mass_kg *= f;
  q.platform_inertia_kgm2 *= f;
  q.wheel_inertia_kgm2 *= f;
  q.ka1_Nm_per_V *= f;
  q.ka2_Nms_per_rad *= f;
  q.viscous_friction *= f;
  q.coulomb_friction *= f;
  return q;
}

}  // namespace wmr::sim
