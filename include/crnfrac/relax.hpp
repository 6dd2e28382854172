#pragma once
// Static relaxation (energy minimisation, FIRE) of a network under the reference forces,
// optionally with the periodic box lengths and tilt relaxed to zero stress. Used for elastic
// constants, the Griffith strip, CRN generation and the fracture run's initial state.
#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/forces.hpp"

namespace crnfrac {

struct RelaxOptions {
  // Stop when max |F_i| over free atoms and every relaxed box force fall below this. The box
  // force of strain component e is -dE/de / sqrt(area) = |stress| * sqrt(area).
  double force_tolerance = 1e-10;
  int max_steps = 200000;
  bool relax_box = false;    // relax periodic box lengths to zero normal stress (atoms follow affinely)
  bool relax_shear = false;  // also relax the tilt to zero shear stress (needs x and y periodic)
  std::span<const std::uint8_t> frozen{};  // empty, or one flag per atom: held in place
  std::span<const std::uint8_t> broken{};  // empty, or one flag per bond (see evaluate)
};

struct RelaxResult {
  int steps = 0;  // force evaluations after the first
  double max_force = 0.0;
  bool converged = false;
  Energy energy;  // of the final state
  Virial virial;  // of the final state: stress = -virial / area
};

// Relaxes `net` in place. The box moves only with relax_box / relax_shear; frozen atoms then
// still follow the box affinely.
RelaxResult relax(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options);

// Upper-triangular homogeneous deformation gradient F = [[xx, xy], [0, yy]], so a cell with
// edges (Lx, 0), (tilt, Ly) stays in that form: r <- F r for every atom and every cell edge.
// Simple shear by gamma is {1, gamma, 1}.
struct Deformation {
  double xx = 1.0;
  double xy = 0.0;
  double yy = 1.0;
};

void deform(Network& net, const Deformation& F);

}  // namespace crnfrac
