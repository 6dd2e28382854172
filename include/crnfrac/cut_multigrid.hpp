#pragma once
// Black-box multigrid for the cut resistor grid (Dendy's operator-dependent interpolation) as a PETSc
// PCMG: a hierarchy of DMDAs that keep every second node and the last one along each axis, each
// fine node interpolated from its coarse neighbours with weights from the operator's stencil collapsed
// along the other axis (so zero across a cut edge and towards a held node), and Galerkin coarse
// operators P^T A P (MatPtAP, recomputed in place). docs/resistance.md, Solve, describes it.
#include <petscksp.h>

#include <array>
#include <vector>

namespace crnfrac {

class CutMultigrid {
public:
  // fine: a 2D DMDA with 1 dof and stencil width 1. Coarsens while the level has more than
  // `coarsest_nodes` nodes, both axes at least 5 nodes and every rank at least 2 coarse nodes per axis.
  explicit CutMultigrid(DM fine, PetscInt coarsest_nodes = 400);
  ~CutMultigrid();
  CutMultigrid(const CutMultigrid&) = delete;
  CutMultigrid& operator=(const CutMultigrid&) = delete;

  int levels() const { return static_cast<int>(levels_.size()); }
  // Makes `pc` a PCMG over this hierarchy: levels, interpolations, one SOR sweep (symmetric) as
  // smoother on every level but the coarsest (a direct solve). Options given later override them.
  void configure(PC pc);
  // The fine operator changed: recomputes the interpolation weights and the coarse operators of
  // `pc` (configured by configure()) in place; the patterns never change.
  void update(PC pc, Mat fine_operator);

private:
  // Matrix entries of one node's 3 x 3 neighbourhood, index (dy + 1) * 3 + (dx + 1).
  using Stencil = std::array<PetscScalar, 9>;
  struct Level {
    DM da = nullptr;
    Mat A = nullptr;  // operator (owned on coarse levels; the caller's on the finest)
    Mat P = nullptr;  // interpolation from the next coarser level (none on the coarsest)
    Vec line_weights = nullptr, local_line_weights = nullptr;  // 2 dof: towards the lower, upper coarse node
    DM line_da = nullptr;
    PetscInt xs = 0, ys = 0, xm = 0, ym = 0, gxs = 0, gys = 0, gxm = 0, gym = 0, nx = 0, ny = 0;
    std::vector<std::array<PetscInt, 9>> neighbour_global;  // -1 off the grid or outside the ghosts
  };

  void interpolate_from_stencils(std::size_t fine);
  std::vector<Stencil> read_stencils(const Level& level) const;

  std::vector<Level> levels_;  // coarsest first, as PCMG counts them
  bool assembled_ = false;
};

}  // namespace crnfrac
