#pragma once
// Elastic constants and sound speeds: measured on any periodic network by relaxed small strains,
// and in closed form for the honeycomb (docs/model.md, Elastic constants and the Rayleigh speed).
#include <mpi.h>

#include <functional>
#include <string>

#include "crnfrac/forces.hpp"
#include "crnfrac/newton_relax.hpp"
#include "crnfrac/relax.hpp"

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
// if the box is not periodic in both axes or strain is outside (0, 0.1). Collective over comm:
// the ten strained relaxations are dealt round-robin to its ranks (each one serial), so the
// result is bitwise the same at any rank count; `progress` (rank 0) hears of each one done.
// `minimiser` chooses the relaxations' minimiser (newton_relax.hpp; Newton needs PETSc running).
ElasticConstants measure_elastic(const Network& net, const Model& model, double strain = 1e-4, MPI_Comm comm = MPI_COMM_SELF,
                                 const std::function<void(const std::string&)>& progress = {},
                                 Minimiser minimiser = Minimiser::automatic);

// Incremental (small-on-large) moduli of a pre-deformed network, the current configuration as
// reference (docs/statics.md "Strained Rayleigh speed"): increments of the nominal stress
// dP_ij = A_ijkl du_k,l with A_ijkl = c_ijkl + delta_ik sigma_jl, c the relaxed second derivative of
// the energy per current area in Green strain, sigma the Cauchy stress. Indices are 0-based (x, y).
struct IncrementalModuli {
  double A[2][2][2][2] = {};
  double sigma[2][2] = {};  // Cauchy stress of the deformed, relaxed state (tension positive)
  double density = 0.0;     // mass per current area
};

struct IncrementalOptions {
  double probe = 1e-4;             // amplitude of the +- probe deformations (central differences)
  double force_tolerance = 1e-11;  // of every relaxation
};

// Deforms `torus` (periodic in x and y; its box as given is the reference, so relax the box first
// for a stress-free one) by F0, relaxes the atoms at fixed box, then takes central differences of
// the relaxed nominal stress P = J sigma G^-T under probes G = 1 +- h e_k e_l. The box holds only
// upper-triangular cells, so each probe G = Q T (QR, Q a rotation) is applied as T and
// P(G) = Q P(T) by rotation invariance. Throws InputError for a non-torus, a probe outside
// (0, 0.01), or a bond of the relaxed deformed state past eps.
IncrementalModuli measure_incremental_moduli(const Network& torus, const Model& model, const Deformation& F0,
                                             const IncrementalOptions& options = {});

// Surface (Rayleigh) wave running along x on a free surface with normal y, from the orthotropic
// part of A (the components with an odd number of x indices vanish for x and y mirror symmetry
// and are dropped; off_axis says how large they were).
struct SurfaceWave {
  double c_R = 0.0;      // surface-wave speed
  double c_limit = 0.0;  // limiting speed: lowest horizontal trace speed of a bulk wave along x
  double off_axis = 0.0; // max |A component odd in x| / max |A component|
};

// Throws InputError if A is not strongly elliptic or no surface wave exists below c_limit.
SurfaceWave surface_wave(const IncrementalModuli& moduli);

}  // namespace crnfrac
