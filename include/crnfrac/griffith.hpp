#pragma once
// The Griffith displacement Delta_G of a gripped strip (docs/model.md, Griffith displacement). Delta is the
// TOTAL relative displacement of the two grips throughout crnfrac.
#include "crnfrac/elastic.hpp"

namespace crnfrac {

struct Griffith {
  double W = 0.0;                  // grip separation (mean top grip y - mean bottom grip y)
  double length = 0.0;             // strip length along x (periodic)
  double n_b = 0.0;                // bonds cut per unit length by the crack (see cut_density)
  double C_discrete = 0.0;         // U / (L_x Delta^2) of the relaxed strip
  double C_continuum = 0.0;        // (B + mu) / (2 W)
  double delta_G_discrete = 0.0;   // sqrt(n_b E_b / C_discrete)
  double delta_G_continuum = 0.0;  // sqrt(n_b E_b / C_continuum)
  double delta_G = 0.0;            // the one used to normalise runs: the discrete value
};

// Minimum number of intact bonds per unit length that a top-to-bottom separating cut must
// cross, within the band |y - y_mid| < W/4 (max-flow min-cut), so it is the honeycomb's
// 1/(sqrt 3 a) for zigzag rows and a well-defined figure for CRNs.
double cut_density(const Network& strip);

// `moduli` supplies B + mu for the continuum value (honeycomb_elastic or a measured torus).
// C_discrete is the second difference of the relaxed strip energy (grips held, interior free)
// at total grip displacements 0 and +-1e-3 W. Throws InputError unless the strip is periodic
// in x, free in y, with bottom and top grips.
Griffith compute_griffith(const Network& strip, const Model& model, const ElasticConstants& moduli);

}  // namespace crnfrac
