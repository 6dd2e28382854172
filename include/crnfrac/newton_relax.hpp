#pragma once
// Newton-Krylov minimisation of a periodic network (docs/crn.md, Closing relaxation): Newton
// steps on the exact Hessian of the bond and angle terms, each solved by conjugate gradients
// preconditioned with PETSc's algebraic multigrid, whose cost per step is O(N) and whose number
// of steps does not grow with the size of the system the way FIRE's does. The box's normal
// strains (and shear) go to zero stress in an outer loop that uses the relaxed box stiffness.
// Serial PETSc (PETSC_COMM_SELF): every rank that calls it does the same arithmetic, so the
// result does not depend on the rank count. PETSc must be running (petsc_initialize()).
#include <string>
#include <vector>

#include "crnfrac/forces.hpp"
#include "crnfrac/relax.hpp"

namespace crnfrac {

// Which minimiser a closing or elastic relaxation uses. automatic: FIRE up to
// kNewtonAboveAtoms atoms (the samples made with FIRE stay bitwise as they were), Newton above.
enum class Minimiser { automatic, fire, newton };
constexpr std::size_t kNewtonAboveAtoms = 200000;

// "auto", "fire" or "newton"; throws InputError naming `what` otherwise.
Minimiser parse_minimiser(const std::string& name, const std::string& what);
bool uses_newton(Minimiser minimiser, std::size_t atoms);

// The Hessian of evaluate's energy (no broken bonds; bonds past eps carry none), row-major
// 2N x 2N entries as (row, column, value) triplets summed per term; for tests.
struct HessianEntry {
  std::int32_t row, column;
  double value;
};
std::vector<HessianEntry> hessian_entries(const Network& net, const std::vector<Angle>& angles, const Model& model);

struct NewtonReport {
  int newton_steps = 0;   // Newton steps on the atoms (all fixed-box solves together)
  int linear_solves = 0;      // CG solves (a Newton step takes one, two if the kept multigrid failed)
  int linear_iterations = 0;  // conjugate-gradient iterations, all solves
  int box_steps = 0;      // outer box updates
  bool converged = false; // max force and box forces below the tolerance
};

// Minimises `net` (periodic in x and y, nothing frozen or broken) to options.force_tolerance,
// with the box under options.relax_box / relax_shear as relax() does. Stops early, unconverged,
// if a step cannot lower the energy (a saddle or a non-convex region): relax() then finishes.
NewtonReport newton_relax(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options);

// relax() with the chosen minimiser: Newton (when chosen) and then FIRE from where it stopped,
// so the stopping rule and the reported figures are relax()'s either way. `report`, if given,
// receives Newton's counts (all zero for FIRE).
RelaxResult minimise(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options,
                     Minimiser minimiser, NewtonReport* report = nullptr);

}  // namespace crnfrac
