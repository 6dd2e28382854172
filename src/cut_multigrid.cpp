#include "crnfrac/cut_multigrid.hpp"

#include <petscdmda.h>

#include <algorithm>
#include <utility>

#include "crnfrac/petsc_call.hpp"

namespace crnfrac {

namespace {

// Along an axis of n nodes the coarse level keeps nodes 0, 2, 4, ... and n - 1: n / 2 + 1 of them,
// so every other node has a kept node on either side.
PetscInt coarse_count(PetscInt n) { return n / 2 + 1; }
bool is_kept(PetscInt i, PetscInt n) { return i % 2 == 0 || i == n - 1; }
PetscInt coarse_index(PetscInt i, PetscInt n) { return i == n - 1 ? coarse_count(n) - 1 : i / 2; }

// Coarse nodes per rank along one axis: those whose fine node the rank owns.
std::vector<PetscInt> coarse_ownership(const PetscInt* fine_ranges, PetscInt ranks, PetscInt n) {
  std::vector<PetscInt> counts(static_cast<std::size_t>(ranks), 0);
  PetscInt start = 0;
  for (PetscInt p = 0; p < ranks; ++p) {
    for (PetscInt i = start; i < start + fine_ranges[p]; ++i) counts[p] += is_kept(i, n);
    start += fine_ranges[p];
  }
  return counts;
}

constexpr std::size_t at(int dx, int dy) { return static_cast<std::size_t>((dy + 1) * 3 + (dx + 1)); }

}  // namespace

CutMultigrid::CutMultigrid(DM fine, PetscInt coarsest_nodes) {
  CRNFRAC_PETSC(PetscObjectReference(reinterpret_cast<PetscObject>(fine)));
  std::vector<DM> dms{fine};
  for (;;) {
    DM f = dms.back();
    PetscInt nx = 0, ny = 0, px = 0, py = 0;
    CRNFRAC_PETSC(DMDAGetInfo(f, nullptr, &nx, &ny, nullptr, &px, &py, nullptr, nullptr, nullptr, nullptr, nullptr,
                              nullptr, nullptr));
    if (nx * ny <= coarsest_nodes || std::min(nx, ny) < 5) break;
    const PetscInt *lx = nullptr, *ly = nullptr;
    CRNFRAC_PETSC(DMDAGetOwnershipRanges(f, &lx, &ly, nullptr));
    const std::vector<PetscInt> clx = coarse_ownership(lx, px, nx), cly = coarse_ownership(ly, py, ny);
    if (*std::min_element(clx.begin(), clx.end()) < 2 || *std::min_element(cly.begin(), cly.end()) < 2) break;
    DM c = nullptr;
    CRNFRAC_PETSC(DMDACreate2d(PetscObjectComm(reinterpret_cast<PetscObject>(f)), DM_BOUNDARY_NONE,
                               DM_BOUNDARY_NONE, DMDA_STENCIL_BOX, coarse_count(nx), coarse_count(ny), px, py, 1, 1,
                               clx.data(), cly.data(), &c));
    CRNFRAC_PETSC(DMSetUp(c));
    dms.push_back(c);
  }
  std::reverse(dms.begin(), dms.end());
  levels_.resize(dms.size());
  for (std::size_t l = 0; l < dms.size(); ++l) {
    Level& v = levels_[l];
    v.da = dms[l];
    DMDAStencilType type{};
    CRNFRAC_PETSC(DMDAGetInfo(v.da, nullptr, &v.nx, &v.ny, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                              nullptr, nullptr, nullptr, &type));
    CRNFRAC_PETSC(DMDAGetCorners(v.da, &v.xs, &v.ys, nullptr, &v.xm, &v.ym, nullptr));
    CRNFRAC_PETSC(DMDAGetGhostCorners(v.da, &v.gxs, &v.gys, nullptr, &v.gxm, &v.gym, nullptr));
    ISLocalToGlobalMapping ltog = nullptr;
    const PetscInt* global = nullptr;
    CRNFRAC_PETSC(DMGetLocalToGlobalMapping(v.da, &ltog));
    CRNFRAC_PETSC(ISLocalToGlobalMappingGetIndices(ltog, &global));
    v.neighbour_global.assign(static_cast<std::size_t>(v.xm * v.ym), {});
    for (PetscInt j = v.ys; j < v.ys + v.ym; ++j)
      for (PetscInt i = v.xs; i < v.xs + v.xm; ++i)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const PetscInt ni = i + dx, nj = j + dy;
            const bool inside = ni >= 0 && ni < v.nx && nj >= 0 && nj < v.ny;
            const bool ghosted = type == DMDA_STENCIL_BOX || dx == 0 || dy == 0;
            v.neighbour_global[(j - v.ys) * v.xm + (i - v.xs)][at(dx, dy)] =
                inside && ghosted ? global[(nj - v.gys) * v.gxm + (ni - v.gxs)] : -1;
          }
    CRNFRAC_PETSC(ISLocalToGlobalMappingRestoreIndices(ltog, &global));
    if (l == 0) continue;
    CRNFRAC_PETSC(DMDACreateCompatibleDMDA(v.da, 2, &v.line_da));
    CRNFRAC_PETSC(DMCreateGlobalVector(v.line_da, &v.line_weights));
    CRNFRAC_PETSC(DMCreateLocalVector(v.line_da, &v.local_line_weights));
    // Interpolation from level l - 1: 1, 2 or 4 coarse neighbours per fine row, by the row's parity.
    const Level& c = levels_[l - 1];
    CRNFRAC_PETSC(MatCreateAIJ(PetscObjectComm(reinterpret_cast<PetscObject>(v.da)), v.xm * v.ym, c.xm * c.ym, PETSC_DETERMINE,
                               PETSC_DETERMINE, 4, nullptr, 4, nullptr, &v.P));
    ISLocalToGlobalMapping fine_map = nullptr, coarse_map = nullptr;
    CRNFRAC_PETSC(DMGetLocalToGlobalMapping(v.da, &fine_map));
    CRNFRAC_PETSC(DMGetLocalToGlobalMapping(c.da, &coarse_map));
    CRNFRAC_PETSC(MatSetLocalToGlobalMapping(v.P, fine_map, coarse_map));
  }
}

CutMultigrid::~CutMultigrid() {
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    Level& v = levels_[l];
    MatDestroy(&v.P);
    VecDestroy(&v.line_weights);
    VecDestroy(&v.local_line_weights);
    DMDestroy(&v.line_da);
    if (l + 1 < levels_.size()) MatDestroy(&v.A);
    DMDestroy(&v.da);
  }
}

void CutMultigrid::configure(PC pc) {
  CRNFRAC_PETSC(PCSetType(pc, PCMG));
  CRNFRAC_PETSC(PCMGSetLevels(pc, levels(), nullptr));
  CRNFRAC_PETSC(PCMGSetGalerkin(pc, PC_MG_GALERKIN_NONE));  // the coarse operators are update()'s
  if (levels() > 1) CRNFRAC_PETSC(PCMGSetDistinctSmoothUp(pc));
  for (int l = 1; l < levels(); ++l) {
    CRNFRAC_PETSC(PCMGSetInterpolation(pc, l, levels_[l].P));
    // A forward Gauss-Seidel sweep down and a backward one up: the V-cycle stays symmetric (CG)
    // at half the cost of symmetric sweeps both ways.
    for (const auto& [smoother_of, sweep] : {std::pair{&PCMGGetSmootherDown, SOR_LOCAL_FORWARD_SWEEP},
                                            std::pair{&PCMGGetSmootherUp, SOR_LOCAL_BACKWARD_SWEEP}}) {
      KSP smoother = nullptr;
      PC sor = nullptr;
      CRNFRAC_PETSC(smoother_of(pc, l, &smoother));
      CRNFRAC_PETSC(KSPSetType(smoother, KSPRICHARDSON));
      CRNFRAC_PETSC(KSPSetTolerances(smoother, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, 1));
      CRNFRAC_PETSC(KSPGetPC(smoother, &sor));
      CRNFRAC_PETSC(PCSetType(sor, PCSOR));
      CRNFRAC_PETSC(PCSORSetSymmetric(sor, sweep));
    }
  }
}

// The matrix entries around each owned node of `level`, read from its operator's rows.
std::vector<CutMultigrid::Stencil> CutMultigrid::read_stencils(const Level& level) const {
  std::vector<Stencil> stencils(level.neighbour_global.size());
  for (std::size_t n = 0; n < stencils.size(); ++n) {
    const auto& neighbours = level.neighbour_global[n];
    const PetscInt row = neighbours[at(0, 0)];
    PetscInt count = 0;
    const PetscInt* cols = nullptr;
    const PetscScalar* vals = nullptr;
    CRNFRAC_PETSC(MatGetRow(level.A, row, &count, &cols, &vals));
    Stencil& s = stencils[n];
    s.fill(0.0);
    for (PetscInt k = 0; k < count; ++k) {
      const auto it = std::find(neighbours.begin(), neighbours.end(), cols[k]);
      if (it != neighbours.end()) s[static_cast<std::size_t>(it - neighbours.begin())] = vals[k];
    }
    CRNFRAC_PETSC(MatRestoreRow(level.A, row, &count, &cols, &vals));
  }
  return stencils;
}

// Interpolation of level `fine` from level fine - 1 (Dendy 1982, symmetric case), with a(d) = -A the
// couplings of a node's stencil and A_c its diagonal:
// - a node kept on both axes takes its coarse node's value;
// - a node between two kept ones along x (kept along y) solves its row with the stencil collapsed
//   along y (the neighbours above and below taken equal to it): weights sum_dy a(-1, dy) / D and
//   sum_dy a(1, dy) / D, D = A_c - a(0, -1) - a(0, 1); likewise along y;
// - a node kept on neither axis solves its row with its edge neighbours interpolated as above.
// A cut edge has a = 0, so nothing is interpolated across it; a held node (identity row) gets 0.
void CutMultigrid::interpolate_from_stencils(std::size_t fine) {
  Level& v = levels_[fine];
  const Level& c = levels_[fine - 1];
  const std::vector<Stencil> stencils = read_stencils(v);
  auto owned = [&v](PetscInt i, PetscInt j) { return static_cast<std::size_t>((j - v.ys) * v.xm + (i - v.xs)); };
  auto divide = [](PetscScalar num, PetscScalar den) { return den > 0.0 ? num / den : 0.0; };

  PetscScalar*** line = nullptr;  // [j][i][0 lower, 1 upper]
  CRNFRAC_PETSC(DMDAVecGetArrayDOF(v.line_da, v.line_weights, &line));
  for (PetscInt j = v.ys; j < v.ys + v.ym; ++j)
    for (PetscInt i = v.xs; i < v.xs + v.xm; ++i) {
      const Stencil& s = stencils[owned(i, j)];
      const bool kept_x = is_kept(i, v.nx), kept_y = is_kept(j, v.ny);
      line[j][i][0] = line[j][i][1] = 0.0;
      if (!kept_x && kept_y) {
        const PetscScalar d = s[at(0, 0)] + s[at(0, -1)] + s[at(0, 1)];
        line[j][i][0] = divide(-(s[at(-1, -1)] + s[at(-1, 0)] + s[at(-1, 1)]), d);
        line[j][i][1] = divide(-(s[at(1, -1)] + s[at(1, 0)] + s[at(1, 1)]), d);
      } else if (kept_x && !kept_y) {
        const PetscScalar d = s[at(0, 0)] + s[at(-1, 0)] + s[at(1, 0)];
        line[j][i][0] = divide(-(s[at(-1, -1)] + s[at(0, -1)] + s[at(1, -1)]), d);
        line[j][i][1] = divide(-(s[at(-1, 1)] + s[at(0, 1)] + s[at(1, 1)]), d);
      }
    }
  CRNFRAC_PETSC(DMDAVecRestoreArrayDOF(v.line_da, v.line_weights, &line));
  CRNFRAC_PETSC(DMGlobalToLocal(v.line_da, v.line_weights, INSERT_VALUES, v.local_line_weights));
  const PetscScalar* const* const* ghost = nullptr;
  CRNFRAC_PETSC(DMDAVecGetArrayDOFRead(v.line_da, v.local_line_weights, &ghost));

  auto coarse_local = [&](PetscInt i, PetscInt j) {
    return (coarse_index(j, v.ny) - c.gys) * c.gxm + (coarse_index(i, v.nx) - c.gxs);
  };
  for (PetscInt j = v.ys; j < v.ys + v.ym; ++j)
    for (PetscInt i = v.xs; i < v.xs + v.xm; ++i) {
      const bool kept_x = is_kept(i, v.nx), kept_y = is_kept(j, v.ny);
      const PetscInt row = (j - v.gys) * v.gxm + (i - v.gxs);
      std::array<PetscInt, 4> cols{};
      std::array<PetscScalar, 4> vals{};
      PetscInt n = 0;
      if (kept_x && kept_y) {
        cols[n] = coarse_local(i, j), vals[n++] = 1.0;
      } else if (kept_y) {
        cols[n] = coarse_local(i - 1, j), vals[n++] = ghost[j][i][0];
        cols[n] = coarse_local(i + 1, j), vals[n++] = ghost[j][i][1];
      } else if (kept_x) {
        cols[n] = coarse_local(i, j - 1), vals[n++] = ghost[j][i][0];
        cols[n] = coarse_local(i, j + 1), vals[n++] = ghost[j][i][1];
      } else {
        const Stencil& s = stencils[owned(i, j)];
        for (int dy : {-1, 1})
          for (int dx : {-1, 1}) {
            // the corner directly, through the edge neighbour beside it along x, and below/above it along y
            const PetscScalar via = -s[at(dx, dy)] - s[at(dx, 0)] * ghost[j][i + dx][dy > 0] -
                                    s[at(0, dy)] * ghost[j + dy][i][dx > 0];
            cols[n] = coarse_local(i + dx, j + dy), vals[n++] = divide(via, s[at(0, 0)]);
          }
      }
      CRNFRAC_PETSC(MatSetValuesLocal(v.P, 1, &row, n, cols.data(), vals.data(), INSERT_VALUES));
    }
  CRNFRAC_PETSC(DMDAVecRestoreArrayDOFRead(v.line_da, v.local_line_weights, &ghost));
  CRNFRAC_PETSC(MatAssemblyBegin(v.P, MAT_FINAL_ASSEMBLY));
  CRNFRAC_PETSC(MatAssemblyEnd(v.P, MAT_FINAL_ASSEMBLY));
}

void CutMultigrid::update(PC pc, Mat fine_operator) {
  levels_.back().A = fine_operator;
  for (std::size_t l = levels_.size() - 1; l > 0; --l) {
    interpolate_from_stencils(l);
    Level& c = levels_[l - 1];
    CRNFRAC_PETSC(MatPtAP(levels_[l].A, levels_[l].P, assembled_ ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX,
                          PETSC_DEFAULT, &c.A));
  }
  if (!assembled_) {
    for (std::size_t l = 0; l < levels_.size(); ++l) {
      KSP down = nullptr, up = nullptr;
      CRNFRAC_PETSC(PCMGGetSmootherDown(pc, static_cast<PetscInt>(l), &down));
      CRNFRAC_PETSC(KSPSetOperators(down, levels_[l].A, levels_[l].A));
      if (l == 0) continue;
      CRNFRAC_PETSC(PCMGGetSmootherUp(pc, static_cast<PetscInt>(l), &up));
      CRNFRAC_PETSC(KSPSetOperators(up, levels_[l].A, levels_[l].A));
    }
    assembled_ = true;
  }
}

}  // namespace crnfrac
