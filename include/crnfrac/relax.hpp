#pragma once
// Static relaxation (energy minimisation) of a network under the reference forces, optionally
// with the periodic box lengths and shear relaxed to zero stress. Used for elastic constants,
// the Griffith strip, CRN generation and the fracture run's initial state.
#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/forces.hpp"

namespace crnfrac {

struct RelaxOptions {
  double force_tolerance = 1e-10;       // stop when max |F_i| (and box stress * area) falls below
  int max_steps = 200000;
  bool relax_box = false;               // relax periodic box lengths to zero normal stress
  std::span<const std::uint8_t> frozen; // empty, or one flag per atom: held in place
  std::span<const std::uint8_t> broken; // empty, or one flag per bond (see evaluate)
};

struct RelaxResult {
  int steps = 0;
  double max_force = 0.0;
  bool converged = false;
  Energy energy;
};

RelaxResult relax(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options);

}  // namespace crnfrac
