#include "crnfrac/elastic.hpp"

#include <fmt/format.h>

#include <cmath>

#include "crnfrac/error.hpp"
#include "crnfrac/relax.hpp"

namespace crnfrac {

double rayleigh_ratio(double q) {
  if (!(q > 0.0 && q < 1.0))
    throw InputError(fmt::format("Rayleigh equation: q = c_t^2/c_l^2 = {} must lie in (0, 1)", q));
  // f(s) = s^3 - 8 s^2 + 8 (3 - 2q) s - 16 (1 - q) has f(0) < 0 < f(1) = 1 and exactly one
  // root in (0, 1) (f rises up to its local maximum and stays positive past it), so bisection
  // to machine precision finds the physical root.
  auto f = [q](double s) { return ((s - 8.0) * s + 8.0 * (3.0 - 2.0 * q)) * s - 16.0 * (1.0 - q); };
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200 && hi - lo > 1e-17; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) < 0.0 ? lo : hi) = mid;
  }
  return std::sqrt(0.5 * (lo + hi));
}

void complete_wave_speeds(ElasticConstants& c) {
  c.lambda = c.B - c.mu;
  c.c_l = std::sqrt((c.B + c.mu) / c.density);  // 2D: lambda + 2 mu = B + mu
  c.c_t = std::sqrt(c.mu / c.density);
  c.c_R = c.c_t * rayleigh_ratio(c.mu / (c.B + c.mu));
}

ElasticConstants honeycomb_elastic(const Model& m) {
  const double sqrt3 = std::sqrt(3.0);
  ElasticConstants c;
  c.B = m.k_r / (2.0 * sqrt3);
  c.mu = 1.5 * sqrt3 * m.k_r * m.k_theta / (m.k_r * m.a * m.a + 4.5 * m.k_theta);
  c.mu_simple = c.mu;
  c.density = m.mass / (0.75 * sqrt3 * m.a * m.a);
  c.C11 = c.C22 = c.B + c.mu;
  c.C12 = c.B - c.mu;
  complete_wave_speeds(c);
  return c;
}

namespace {

struct Stress {
  double xx = 0.0, yy = 0.0, xy = 0.0;
};

// Relaxed stress (tension positive) after deforming the reference by F at fixed box.
Stress relaxed_stress(const Network& reference, const std::vector<Angle>& angles, const Model& model,
                      const Deformation& F) {
  Network net = reference;
  deform(net, F);
  const RelaxResult r = relax(net, angles, model, {});
  if (!r.converged)
    throw std::runtime_error(fmt::format("elastic: relaxation at fixed strain did not converge (max force {:g})", r.max_force));
  const double area = net.box.area();
  return {-r.virial.xx / area, -r.virial.yy / area, -0.5 * (r.virial.xy + r.virial.yx) / area};
}

}  // namespace

ElasticConstants measure_elastic(const Network& sample, const Model& model, double strain) {
  if (!(sample.box.periodic[0] && sample.box.periodic[1]))
    throw InputError("elastic constants need a sample periodic in x and y (a torus)");
  if (!(strain > 0.0 && strain < 0.1))
    throw InputError(fmt::format("--strain {} must lie in (0, 0.1)", strain));
  const std::vector<Angle> angles = derive_angles(sample);
  Network reference = sample;
  RelaxOptions zero_stress;
  zero_stress.relax_box = zero_stress.relax_shear = true;
  const RelaxResult r0 = relax(reference, angles, model, zero_stress);
  if (!r0.converged)
    throw std::runtime_error(fmt::format("elastic: zero-stress relaxation did not converge (max force {:g})", r0.max_force));

  // Central difference of the relaxed stress in each deformation, divided by 2 * strain.
  auto slope = [&](double xx, double xy, double yy) {
    const Stress p = relaxed_stress(reference, angles, model, {1.0 + strain * xx, strain * xy, 1.0 + strain * yy});
    const Stress m = relaxed_stress(reference, angles, model, {1.0 - strain * xx, -strain * xy, 1.0 - strain * yy});
    const double h = 2.0 * strain;
    return Stress{(p.xx - m.xx) / h, (p.yy - m.yy) / h, (p.xy - m.xy) / h};
  };
  ElasticConstants c;
  const Stress iso = slope(1, 0, 1);     // e_xx = e_yy = e: mean stress = 2 B e
  const Stress pure = slope(1, 0, -1);   // e_xx = -e_yy = e: sigma_xx - sigma_yy = 4 mu e
  const Stress simple = slope(0, 1, 0);  // x += gamma y: sigma_xy = mu gamma
  const Stress uni_x = slope(1, 0, 0);
  const Stress uni_y = slope(0, 0, 1);
  c.B = 0.25 * (iso.xx + iso.yy);
  c.mu = 0.25 * (pure.xx - pure.yy);
  c.mu_simple = simple.xy;
  c.C11 = uni_x.xx;
  c.C22 = uni_y.yy;
  c.C12 = 0.5 * (uni_x.yy + uni_y.xx);
  c.density = static_cast<double>(sample.atom_count()) * model.mass / reference.box.area();
  complete_wave_speeds(c);
  return c;
}

}  // namespace crnfrac
