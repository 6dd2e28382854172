#pragma once
// Elastic constants and sound speeds: measured on any periodic network by relaxed small strains,
// and in closed form for the honeycomb (physics.md section 2).
#include "crnfrac/forces.hpp"

namespace crnfrac {

struct ElasticConstants {
  double B = 0.0;          // 2D bulk modulus lambda + mu
  double mu = 0.0;         // shear modulus from pure shear (exx = -eyy)
  double mu_simple = 0.0;  // shear modulus from simple shear (exy)
  double C11 = 0.0, C22 = 0.0, C12 = 0.0;
  double lambda = 0.0;
  double density = 0.0;    // mass per area
  double c_l = 0.0, c_t = 0.0, c_R = 0.0;
};

// Rayleigh speed ratio xi = c_R / c_t for q = c_t^2 / c_l^2 in (0, 1).
double rayleigh_ratio(double q);

// Fills lambda, wave speeds and c_R from B, mu, density.
void complete_wave_speeds(ElasticConstants& c);

// Closed forms for the perfect honeycomb of the model.
ElasticConstants honeycomb_elastic(const Model& model);

// Relaxes a copy of `net` (periodic in x and y) with box and tilt to zero stress, then takes
// central differences of the relaxed stress under +-strain isotropic, pure-shear, simple-shear
// and uniaxial deformations (docs/statics.md). c_t uses the pure-shear mu. Throws InputError
// if the box is not periodic in both axes or strain is outside (0, 0.1).
ElasticConstants measure_elastic(const Network& net, const Model& model, double strain = 1e-4);

}  // namespace crnfrac
