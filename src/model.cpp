#include "crnfrac/model.hpp"

#include <fmt/format.h>

#include <cmath>

#include "crnfrac/error.hpp"

namespace crnfrac {

double highest_mode_omega2(const Model& model) {
  return (3.0 * model.k_r + 13.5 * model.k_theta / (model.a * model.a)) / model.mass;
}

double stable_dt(const Model& model, double eta) { return -eta + std::sqrt(eta * eta + 4.0 / highest_mode_omega2(model)); }

void validate(const Model& m) {
  auto require = [](bool ok, const char* key, double value, const char* range) {
    if (!ok || !std::isfinite(value)) throw InputError(fmt::format("model parameter {} = {} is out of range: {}", key, value, range));
  };
  require(m.a > 0.0, "a", m.a, "must be > 0");
  require(m.k_r > 0.0, "k_r", m.k_r, "must be > 0");
  require(m.k_theta >= 0.0, "k_theta", m.k_theta, "must be >= 0");
  require(m.break_ratio > 1.0, "break_ratio", m.break_ratio, "must be > 1");
  require(m.mass > 0.0, "mass", m.mass, "must be > 0");
  require(m.cos_theta0 >= -1.0 && m.cos_theta0 <= 1.0, "cos_theta0", m.cos_theta0, "must lie in [-1, 1]");
}

}  // namespace crnfrac
