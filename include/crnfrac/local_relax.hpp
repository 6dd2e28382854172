#pragma once
// Energy, forces and FIRE minimisation on a subset of a periodic network: the free atoms of a
// region, the shell atoms that their terms reach (held fixed), and only the terms that touch a
// free atom. Terms among fixed atoms are left out: they are the same before and after a bond
// switch inside the region, so they cancel in every energy difference, and the cost of a move
// depends on the region size only, never on N. With every atom free it is a global relaxation
// at fixed box.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

struct LocalTerms {
  std::vector<std::int32_t> atoms;  // global ids; atoms[0, free_count) are free, the rest fixed
  std::size_t free_count = 0;
  std::vector<std::array<std::int32_t, 2>> bonds;   // local ids
  std::vector<std::array<std::int32_t, 3>> angles;  // local ids: vertex, end1, end2
};

// Energy of the terms; forces (size atoms.size(), overwritten) unless `forces` is empty.
// Separations are minimum images, so positions may be wrapped or not.
double local_energy(const LocalTerms& terms, std::span<const Vec2> x, const Box& box, const Model& model,
                    std::span<Vec2> forces);

struct FireOptions {
  double force_tolerance = 1e-3;  // converged when max |F| over free atoms is below
  int max_steps = 2000;
  double dt_start = 0.1, dt_max = 0.8;  // stable MD step is < 2/omega_max ~ 1 (docs/model.md, Time integration)
  // Barkema-Mousseau early stop: give up once the estimated lower bound of the relaxed energy,
  // E - |F|^2 / (2 k_soft), is above `give_up_above` (checked every `check_every` steps).
  double give_up_above = 1e300;
  double k_soft = 0.05;
  int check_every = 10;
};

struct FireResult {
  double energy = 0.0;
  double max_force = 0.0;
  int steps = 0;
  bool converged = false;
  bool gave_up = false;
};

// Minimises local_energy over the free atoms of `terms`, moving x[0, free_count) in place.
FireResult fire_minimise(const LocalTerms& terms, std::span<Vec2> x, const Box& box, const Model& model,
                         const FireOptions& options);

}  // namespace crnfrac
