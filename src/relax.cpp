// FIRE 2.0 (fire.hpp) with semi-implicit Euler steps. The box, when relaxed, adds up to three
// degrees of freedom: eta = e * sqrt(area) for the strains e_xx, e_yy and the simple shear,
// whose generalised forces -dE/d(eta) are virial components / sqrt(area). That scaling gives
// the box modes a stiffness of order the elastic moduli, i.e. inside the atomic spectrum.
#include "crnfrac/relax.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "crnfrac/fire.hpp"

namespace crnfrac {

void deform(Network& net, const Deformation& F) {
  for (Vec2& r : net.position) r = {F.xx * r.x + F.xy * r.y, F.yy * r.y};
  Box& box = net.box;
  box.tilt = F.xx * box.tilt + F.xy * box.length.y;
  box.length = {F.xx * box.length.x, F.yy * box.length.y};
}

namespace {

constexpr int kDelaySteps = 20;  // FIRE 2.0: no dt decrease in the first steps

enum BoxDof { kStrainXX, kStrainYY, kShear };

}  // namespace

RelaxResult relax(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options) {
  const std::size_t n = net.atom_count();
  if (!options.frozen.empty() && options.frozen.size() != n)
    throw std::invalid_argument("relax: frozen mask size differs from the atom count");
  if (!options.broken.empty() && options.broken.size() != net.bond_count())
    throw std::invalid_argument("relax: broken mask size differs from the bond count");
  if (options.relax_shear && !(net.box.periodic[0] && net.box.periodic[1]))
    throw std::invalid_argument("relax: shear relaxation needs a box periodic in x and y");
  const std::array<bool, 3> box_free{options.relax_box && net.box.periodic[0],
                                     options.relax_box && net.box.periodic[1], options.relax_shear};
  auto is_frozen = [&](std::size_t i) { return !options.frozen.empty() && options.frozen[i] != 0; };

  std::vector<Vec2> force(n);
  std::array<double, 3> box_force{};
  ForceResult current;
  double max_force = 0.0;
  auto compute = [&] {
    current = evaluate(net, angles, model, force, options.broken);
    max_force = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (is_frozen(i)) force[i] = {};
      max_force = std::max(max_force, norm(force[i]));
    }
    const double scale = 1.0 / std::sqrt(net.box.area());
    const Virial& w = current.virial;
    const std::array<double, 3> generalised{w.xx, w.yy, 0.5 * (w.xy + w.yx)};
    for (int k = 0; k < 3; ++k) {
      box_force[k] = box_free[k] ? generalised[k] * scale : 0.0;
      max_force = std::max(max_force, std::abs(box_force[k]));
    }
  };

  // Time step from the honeycomb's highest phonon; dt_max stays below the symplectic-Euler limit
  // 2 / omega.
  const double omega_max = std::sqrt(highest_mode_omega2(model));
  const double dt_max = 1.0 / omega_max;
  const double max_move = 0.05 * model.a;  // per step, guards against wild first steps
  FireControl fire{.dt = 0.1 * dt_max, .dt_max = dt_max, .dt_min = 0.02 * dt_max, .delay_steps = kDelaySteps};

  std::vector<Vec2> vel(n);
  std::array<double, 3> box_vel{};
  compute();
  RelaxResult out;
  for (out.steps = 0; out.steps < options.max_steps && max_force >= options.force_tolerance; ++out.steps) {
    double power = 0.0;
    for (std::size_t i = 0; i < n; ++i) power += dot(force[i], vel[i]);
    for (int k = 0; k < 3; ++k) power += box_force[k] * box_vel[k];
    if (!fire.update(power, out.steps)) {
      // Step back half a step (FIRE 2.0) and stop.
      for (std::size_t i = 0; i < n; ++i) net.position[i] -= (0.5 * fire.dt) * vel[i];
      std::fill(vel.begin(), vel.end(), Vec2{});
      box_vel = {};
    }
    const double dt = fire.dt;

    // Semi-implicit Euler velocity update, then FIRE's mixing toward the force direction.
    double v2 = 0.0, f2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      vel[i] += (dt / model.mass) * force[i];
      v2 += dot(vel[i], vel[i]);
      f2 += dot(force[i], force[i]);
    }
    for (int k = 0; k < 3; ++k) {
      box_vel[k] += (dt / model.mass) * box_force[k];
      v2 += box_vel[k] * box_vel[k];
      f2 += box_force[k] * box_force[k];
    }
    if (f2 > 0.0) {
      const double alpha = fire.alpha, mix = fire.mix_weight(v2, f2);
      for (std::size_t i = 0; i < n; ++i) vel[i] = (1.0 - alpha) * vel[i] + mix * force[i];
      for (int k = 0; k < 3; ++k) box_vel[k] = (1.0 - alpha) * box_vel[k] + mix * box_force[k];
    }

    double fastest = 0.0;
    for (std::size_t i = 0; i < n; ++i) fastest = std::max(fastest, norm(vel[i]));
    for (int k = 0; k < 3; ++k) fastest = std::max(fastest, std::abs(box_vel[k]));
    const double step = fastest * dt > max_move ? max_move / fastest : dt;
    for (std::size_t i = 0; i < n; ++i) net.position[i] += step * vel[i];
    if (box_free[kStrainXX] || box_free[kStrainYY] || box_free[kShear]) {
      const double scale = step / std::sqrt(net.box.area());
      deform(net, {1.0 + scale * box_vel[kStrainXX], scale * box_vel[kShear], 1.0 + scale * box_vel[kStrainYY]});
    }
    compute();
  }
  out.max_force = max_force;
  out.converged = max_force < options.force_tolerance;
  out.energy = current.energy;
  out.virial = current.virial;
  return out;
}

}  // namespace crnfrac
