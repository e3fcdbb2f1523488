// Checks of contact parameters (the law itself is inline in the header).
#include "clumpcore/dem/contact.hpp"

#include <string>

#include "clumpcore/geometry.hpp"

namespace clumpcore::dem {

void Material::check(const char* what) const {
  auto bad = [&](const char* field, double v, const char* rule) {
    throw InputError(std::string(what) + " material: " + field + " = " + std::to_string(v) +
                     " (" + rule + ")");
  };
  if (!(modulus > 0) || !std::isfinite(modulus)) bad("modulus", modulus, "must be > 0");
  if (!(kappa > 0) || !std::isfinite(kappa)) bad("kappa", kappa, "kn/ks must be > 0");
  if (!(friction >= 0) || !std::isfinite(friction)) bad("friction", friction, "must be >= 0");
  if (!(beta_n >= 0 && beta_n < 1)) bad("beta_n", beta_n, "critical ratio must be in [0, 1)");
  if (!(beta_s >= 0 && beta_s < 1)) bad("beta_s", beta_s, "critical ratio must be in [0, 1)");
}

}  // namespace clumpcore::dem
