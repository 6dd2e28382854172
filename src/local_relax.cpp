#include "crnfrac/local_relax.hpp"

#include <algorithm>
#include <cmath>

#include "crnfrac/fire.hpp"

namespace crnfrac {

double local_energy(const LocalTerms& terms, std::span<const Vec2> x, const Box& box, const Model& model,
                    std::span<Vec2> forces) {
  const bool want_forces = !forces.empty();
  if (want_forces) std::fill(forces.begin(), forces.end(), Vec2{});
  double energy = 0.0;
  for (const auto& [i, j] : terms.bonds) {
    const Vec2 d = box.minimum_image(x[j] - x[i]);
    const double r = norm(d);
    const double stretch = r - model.a;
    energy += 0.5 * model.k_r * stretch * stretch;
    if (want_forces) {
      const Vec2 f = (model.k_r * stretch / r) * d;
      forces[i] += f;
      forces[j] -= f;
    }
  }
  for (const auto& [v, e1, e2] : terms.angles) {
    const Vec2 u = box.minimum_image(x[e1] - x[v]);
    const Vec2 w = box.minimum_image(x[e2] - x[v]);
    const double uu = dot(u, u), ww = dot(w, w);
    const double inv_uw = 1.0 / std::sqrt(uu * ww);
    const double c = dot(u, w) * inv_uw;
    const double dc = c - model.cos_theta0;
    energy += 0.5 * model.k_theta * dc * dc;
    if (want_forces) {
      const Vec2 f1 = (-model.k_theta * dc) * (inv_uw * w - (c / uu) * u);
      const Vec2 f2 = (-model.k_theta * dc) * (inv_uw * u - (c / ww) * w);
      forces[e1] += f1;
      forces[e2] += f2;
      forces[v] -= f1 + f2;
    }
  }
  return energy;
}

// FIRE (fire.hpp, without the FIRE 2.0 delay and half-step back) with unit masses and
// semi-implicit Euler steps.
FireResult fire_minimise(const LocalTerms& terms, std::span<Vec2> x, const Box& box, const Model& model,
                         const FireOptions& opt) {
  const std::size_t nf = terms.free_count;
  std::vector<Vec2> f(terms.atoms.size()), v(nf);
  FireControl fire{.dt = opt.dt_start, .dt_max = opt.dt_max};
  FireResult out;
  for (out.steps = 0;; ++out.steps) {
    out.energy = local_energy(terms, x, box, model, f);
    double f2_max = 0.0, f2_sum = 0.0, power = 0.0, v2 = 0.0;
    for (std::size_t i = 0; i < nf; ++i) {
      const double f2 = dot(f[i], f[i]);
      f2_max = std::max(f2_max, f2);
      f2_sum += f2;
      power += dot(f[i], v[i]);
      v2 += dot(v[i], v[i]);
    }
    out.max_force = std::sqrt(f2_max);
    if (out.max_force < opt.force_tolerance) { out.converged = true; break; }
    if (out.steps >= opt.max_steps) break;
    if (out.steps % opt.check_every == 0 && out.energy - f2_sum / (2.0 * opt.k_soft) > opt.give_up_above) {
      out.gave_up = true;
      break;
    }
    if (power > 0.0) {  // mixed with this step's alpha, before the control updates it
      const double alpha = fire.alpha, mix = fire.mix_weight(v2, f2_sum);
      for (std::size_t i = 0; i < nf; ++i) v[i] = (1.0 - alpha) * v[i] + mix * f[i];
    }
    if (!fire.update(power, out.steps)) std::fill(v.begin(), v.end(), Vec2{});
    for (std::size_t i = 0; i < nf; ++i) {
      v[i] += fire.dt * f[i];
      x[i] += fire.dt * v[i];
    }
  }
  return out;
}

}  // namespace crnfrac
