#pragma once
// The paper's force field (eq. 1) and its breaking threshold; m = k_r = 1, a = 4 by default.

namespace crnfrac {

struct Model {
  double a = 4.0;             // rest bond length
  double k_r = 1.0;           // bond stiffness: energy 1/2 k_r (r - a)^2 per bond
  double k_theta = 1.0;       // bending stiffness: 1/2 k_theta (cos t - cos t0)^2 per angle
  double cos_theta0 = -0.5;   // cos 120 deg
  double break_ratio = 1.25;  // a bond breaks when r > eps = break_ratio * a
  double mass = 1.0;

  double eps() const { return break_ratio * a; }
  // Energy of a broken bond in the piecewise-linear law: 1/2 k_r (eps - a)^2.
  double broken_bond_energy() const { return 0.5 * k_r * (eps() - a) * (eps() - a); }
};

// The honeycomb's highest mode (the zone-centre optical mode), omega_max^2 = (3 k_r + 13.5
// k_theta / a^2) / m: the stability scale of every explicit step, MD and FIRE (docs/model.md,
// Time integration). A CRN's is close to it but not identical.
double highest_mode_omega2(const Model& model);
// Stability limit of semi-implicit Euler for that mode with the Kelvin dashpot:
// dt_max = -eta + sqrt(eta^2 + 4 / omega_max^2).
double stable_dt(const Model& model, double eta);

// Throws InputError unless every parameter is in its allowed range.
void validate(const Model& model);

}  // namespace crnfrac
