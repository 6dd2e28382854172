#include "crnfrac/holding.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "crnfrac/strip.hpp"
#include "crnfrac/relax.hpp"

namespace crnfrac {

double affine_holding_limit(const Network& strip, const Model& model) {
  const auto [bottom, top] = grip_levels(strip, "sample");
  const double width = top - bottom, eps = model.eps();
  double limit = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < strip.bond_count(); ++b) {
    // |(dx, dy (1 + delta/W))| = eps.
    const Vec2 d = strip.bond_vector(b);
    if (std::abs(d.y) < 1e-12 * eps) continue;
    const double stretch = std::sqrt(std::max(eps * eps - d.x * d.x, 0.0)) / std::abs(d.y) - 1.0;
    limit = std::min(limit, stretch * width);
  }
  return std::max(limit, 0.0);
}

HoldingCheck check_holding(const Network& strip, const std::vector<Angle>& angles, const Model& model, double delta,
                           double force_tolerance, int max_steps, bool affine_start) {
  HoldingCheck check;
  check.delta = delta;
  check.affine_start = affine_start;
  check.affine_limit = affine_holding_limit(strip, model);
  Network strained = strip;
  apply_affine_strain(strained, delta);
  check.affine_stretch = max_stretch(strained, model);

  // Breaking off, as in the fracture start: bonds past eps keep their linear force.
  Model unbreakable = model;
  unbreakable.break_ratio = 1e6;
  const std::vector<std::uint8_t> grips = grip_mask(strip);
  RelaxOptions options;
  options.force_tolerance = force_tolerance;
  options.max_steps = max_steps;
  options.frozen = grips;
  const RelaxResult r = relax(strained, angles, unbreakable, options);
  check.relax_steps = r.steps;
  check.relax_converged = r.converged;
  check.relaxed_stretch = max_stretch(strained, model);

  const double eps = model.eps();
  check.relaxed_limit = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < strip.bond_count(); ++b) {
    const double r0 = norm(strip.bond_vector(b)), r1 = norm(strained.bond_vector(b));
    if (r1 > r0) check.relaxed_limit = std::min(check.relaxed_limit, delta * (eps - r0) / (r1 - r0));
  }
  check.relaxed_limit = std::max(check.relaxed_limit, 0.0);
  return check;
}

std::optional<std::string> holding_refusal(const HoldingCheck& check, double delta_G) {
  if (check.holds()) return std::nullopt;
  auto in_delta_G = [&](double d) { return std::isfinite(delta_G) ? fmt::format(" (= {:.4g} Delta_G)", d / delta_G) : std::string(); };
  const bool affine = check.affine_start && check.affine_stretch >= 1.0;
  return fmt::format("delta: {:.6g}{} stretches the uniformly strained sample ({}) to r = {:.4g} eps: bonds would break before "
                     "the crack runs; use a smaller delta (this sample holds about {:.4g}{})",
                     check.delta, in_delta_G(check.delta), affine ? "affine" : "relaxed",
                     affine ? check.affine_stretch : check.relaxed_stretch, check.limit(), in_delta_G(check.limit()));
}

}  // namespace crnfrac
