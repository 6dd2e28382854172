#include "crnfrac/resistance.hpp"

#include <fmt/format.h>
#include <petscdmda.h>
#include <petscksp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>

#include "crnfrac/cpu_time.hpp"
#include "crnfrac/cut_multigrid.hpp"
#include "crnfrac/disjoint_sets.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/grid_cholesky.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/petsc_call.hpp"
#include "crnfrac/rings.hpp"

namespace crnfrac {

namespace {

// PETSc's own report of an error (a traceback of many lines) is replaced by its first message,
// kept here for crnfrac's one-line error.
std::string g_petsc_message;
PetscErrorCode keep_first_message(MPI_Comm, int, const char*, const char*, PetscErrorCode code, PetscErrorType type,
                                  const char* message, void*) {
  if (type == PETSC_ERROR_INITIAL) {
    g_petsc_message = message ? message : "";
    std::replace(g_petsc_message.begin(), g_petsc_message.end(), '\n', ' ');
  }
  return code;
}

// Options are the user's: a rejected one is an input error (PETSc's first message says which one and why).
void check_options(PetscErrorCode code, const std::string& prefix) {
  if (code != 0)
    throw InputError(fmt::format("PETSc options -{}*: rejected: {} (PETSc error {})", prefix, petsc_error_message(),
                                 static_cast<int>(code)));
}

bool g_petsc_started_here = false;

// Touching cases (a segment through a grid node, along a grid line) are decided as if every grid node
// sat at node + (e, e^2) for an infinitesimal e > 0: one consistent shift of the whole grid, so
// barriers made of several segments stay closed and no orientation is ever zero.
int side_of_node(Vec2 p, Vec2 q, Vec2 node) {
  const Vec2 d = q - p;
  const double v = cross(d, node - p);
  if (v != 0.0) return v > 0.0 ? 1 : -1;
  if (d.y != 0.0) return d.y > 0.0 ? -1 : 1;  // cross(d, (e, e^2)) = -d.y e + d.x e^2
  return d.x > 0.0 ? 1 : -1;
}

// Side of point p relative to the grid edge from node `from` along +x (horizontal) or +y.
int side_of_point(Vec2 from, bool horizontal, Vec2 p) {
  if (horizontal) return p.y != from.y ? (p.y > from.y ? 1 : -1) : -1;
  return p.x != from.x ? (p.x < from.x ? 1 : -1) : 1;
}

bool crosses(const Segment& s, Vec2 from, Vec2 to, bool horizontal) {
  return side_of_node(s.a, s.b, from) != side_of_node(s.a, s.b, to) &&
         side_of_point(from, horizontal, s.a) != side_of_point(from, horizontal, s.b);
}

constexpr double kFree = -1.0;  // marks an unknown potential in the `fixed` vector

}  // namespace

void petsc_initialize() {
  PetscBool running = PETSC_FALSE;
  CRNFRAC_PETSC(PetscInitialized(&running));
  if (running) return;
  // PETSc's signal handler would take over SIGSEGV/SIGFPE for the whole program (tests, MPI).
  CRNFRAC_PETSC(PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr));
  PETSC_COMM_WORLD = MPI_COMM_WORLD;
  CRNFRAC_PETSC(PetscInitializeNoArguments());
  CRNFRAC_PETSC(PetscPushErrorHandler(keep_first_message, nullptr));
  g_petsc_started_here = true;
}

std::string petsc_error_message() { return g_petsc_message; }

void petsc_finalize() {
  if (!g_petsc_started_here) return;
  g_petsc_started_here = false;
  CRNFRAC_PETSC(PetscFinalize());
}

ResistorGrid grid_covering(std::span<const Vec2> points, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing))
    throw InputError(fmt::format("resistor grid: spacing {} must be > 0", spacing));
  if (points.empty()) throw InputError("resistor grid: the sample has no atoms");
  Vec2 lo = points.front(), hi = points.front();
  for (Vec2 p : points) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
  }
  // Spans within 1e-9 h of a whole number of cells are not padded by a round-off cell.
  auto nodes = [spacing](double span) { return static_cast<double>(std::ceil(span / spacing - 1e-9)) + 1.0; };
  const double nx = std::max(1.0, nodes(hi.x - lo.x)), ny = std::max(2.0, nodes(hi.y - lo.y));
  if (nx * ny > static_cast<double>(std::numeric_limits<PetscInt>::max()))
    throw InputError(fmt::format("resistor grid: {} x {} nodes is too many; use a larger spacing", nx, ny));
  ResistorGrid grid;
  grid.spacing = spacing;
  grid.nx = static_cast<int>(nx);
  grid.ny = static_cast<int>(ny);
  grid.origin = {0.5 * (lo.x + hi.x) - 0.5 * (nx - 1) * spacing, 0.5 * (lo.y + hi.y) - 0.5 * (ny - 1) * spacing};
  return grid;
}

namespace {

Segment perpendicular_bisector(Vec2 start, Vec2 d) {
  const double half = 0.5 * std::sqrt(3.0);
  const Vec2 mid = start + 0.5 * d, n{-half * d.y, half * d.x};
  return {mid - n, mid + n};
}

// Vertex mean of each ring walked with minimum-image steps; only rings that close up with positive
// area are real rings (the outer face of a strip runs clockwise, or around the periodic x axis).
std::vector<std::optional<Vec2>> ring_centroids(const Network& net, const Rings& rings) {
  std::vector<std::optional<Vec2>> centroid(rings.atoms.size());
  for (std::size_t r = 0; r < rings.atoms.size(); ++r) {
    const auto& ring = rings.atoms[r];
    Vec2 p = net.position[ring[0]], sum{0.0, 0.0};
    double area2 = 0.0, perimeter = 0.0;
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const Vec2 step = net.box.minimum_image(net.position[ring[(k + 1) % ring.size()]] - net.position[ring[k]]);
      sum += p;
      area2 += cross(p, p + step);
      perimeter += norm(step);
      p += step;
    }
    if (norm(p - net.position[ring[0]]) <= 1e-9 * perimeter && area2 > 0.0)
      centroid[r] = (1.0 / static_cast<double>(ring.size())) * sum;
  }
  return centroid;
}

std::vector<Segment> ring_dual_edges(const Network& net) {
  const Rings rings = find_rings(net);
  const std::vector<std::optional<Vec2>> centroid = ring_centroids(net, rings);
  const Adjacency adj = build_adjacency(net);
  // side[b][0]: the ring walking bond b from its first atom to its second; side[b][1]: the other way.
  std::vector<std::array<std::int32_t, 2>> side(net.bond_count(), {-1, -1});
  for (std::size_t r = 0; r < rings.atoms.size(); ++r) {
    const auto& ring = rings.atoms[r];
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const std::int32_t u = ring[k], v = ring[(k + 1) % ring.size()];
      for (std::int32_t e = adj.offset[u]; e < adj.offset[u + 1]; ++e)
        if (adj.neighbour[e] == v) side[adj.bond[e]][net.bonds[adj.bond[e]][0] == u ? 0 : 1] = static_cast<std::int32_t>(r);
    }
  }
  std::vector<Segment> edges(net.bond_count());
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const Vec2 start = net.position[net.bonds[b][0]], d = net.bond_vector(b), mid = start + 0.5 * d;
    std::vector<Vec2> ends;
    for (std::int32_t r : side[b])
      if (r >= 0 && centroid[r]) ends.push_back(mid + net.box.minimum_image(*centroid[r] - mid));
    if (ends.size() == 2 && !(ends[0] == ends[1])) {
      edges[b] = {ends[0], ends[1]};
    } else if (!ends.empty()) {
      edges[b] = {ends[0], 2.0 * mid - ends[0]};
    } else {
      edges[b] = perpendicular_bisector(start, d);
    }
  }
  return edges;
}

}  // namespace

std::vector<Segment> bond_segments(const Network& reference, CutRule rule) {
  if (rule == CutRule::dual) return ring_dual_edges(reference);
  std::vector<Segment> segments(reference.bond_count());
  for (std::size_t b = 0; b < reference.bond_count(); ++b) {
    const Vec2 start = reference.position[reference.bonds[b][0]], d = reference.bond_vector(b);
    segments[b] = rule == CutRule::literal ? Segment{start, start + d} : perpendicular_bisector(start, d);
  }
  return segments;
}

std::vector<Segment> crack_segments(const Network& reference, std::span<const Segment> per_bond,
                                    std::span<const std::int32_t> broken) {
  const bool periodic_x = reference.box.periodic[0];
  std::vector<Segment> segments;
  segments.reserve(broken.size() * (periodic_x ? 3 : 1));
  for (std::int32_t b : broken) {
    if (b < 0 || static_cast<std::size_t>(b) >= per_bond.size())
      throw InputError(fmt::format("broken bonds: index {} out of range [0, {})", b, per_bond.size()));
    const Segment s = per_bond[b];
    segments.push_back(s);
    if (!periodic_x) continue;
    for (double shift : {-reference.box.length.x, reference.box.length.x})
      segments.push_back({s.a + Vec2{shift, 0.0}, s.b + Vec2{shift, 0.0}});
  }
  return segments;
}

std::vector<Segment> crack_segments(const Network& reference, std::span<const std::int32_t> broken, CutRule rule) {
  return crack_segments(reference, bond_segments(reference, rule), broken);
}

std::vector<std::int32_t> straight_cut_bonds(const Network& reference, double y_cut, double x_end) {
  std::vector<std::int32_t> cut;
  for (std::size_t b = 0; b < reference.bond_count(); ++b) {
    const Vec2 p = reference.position[reference.bonds[b][0]], d = reference.bond_vector(b);
    if ((p.y - y_cut) * (p.y + d.y - y_cut) < 0.0 && p.x + 0.5 * d.x < x_end)
      cut.push_back(static_cast<std::int32_t>(b));
  }
  return cut;
}

struct ResistanceSolver::Impl {
  MPI_Comm comm;
  ResistorGrid grid;
  std::string prefix;
  DM da = nullptr;
  Mat A = nullptr;
  KSP ksp = nullptr;
  std::unique_ptr<CutMultigrid> multigrid;  // -res_pc_type mg: its hierarchy
  std::unique_ptr<GridCholesky> factor;     // -res_pc_type shell: the factor, on the first rank only
  bool factored = false;                    // the preconditioner is that factor
  Vec natural = nullptr, gathered = nullptr;  // natural ordering, and all of it on the first rank
  VecScatter to_first = nullptr;
  Vec x = nullptr, b = nullptr, fixed = nullptr, labels = nullptr, local = nullptr;
  // Owned block [xs, xs + xm) x [ys, ys + ym) and ghosted block [gxs, gxs + gxm) x [gys, gys + gym).
  PetscInt xs = 0, ys = 0, xm = 0, ym = 0, gxs = 0, gys = 0, gxm = 0, gym = 0;
  // Conductance (1 intact, 0 cut or off the grid) of the edges to (i+1, j) and (i, j+1), ghosted block.
  std::vector<std::uint8_t> right, up;
  // The matrix row of each owned node as assembled last: centre, then west, east, south, north.
  using Row = std::array<std::int8_t, 5>;
  std::vector<Row> rows;
  bool assembled = false;

  std::size_t ghosted(PetscInt i, PetscInt j) const { return static_cast<std::size_t>((j - gys) * gxm + (i - gxs)); }
  std::size_t owned(PetscInt i, PetscInt j) const { return static_cast<std::size_t>((j - ys) * xm + (i - xs)); }
  bool owns_top() const { return ys + ym == grid.ny; }
  bool owns_bottom() const { return ys == 0; }

  std::int64_t cut_edges(std::span<const Segment> cracks);
  std::vector<double> pin_values(bool& connected);
  void assemble();
  void measure(ResistanceResult& r);
  void use_factor(PC pc);
  double update_factor(const std::vector<double>& value, ResistanceResult& r);
  // Global vector <-> all nodes in natural order on the first rank (`gathered`).
  void gather(Vec v);
  void scatter(Vec v);
  static PetscErrorCode apply_factor(PC pc, Vec r, Vec z);
  // Copies the ghosted values of global vector `v` into `local` and returns read access to them.
  const PetscScalar* const* ghosted_view(Vec v) {
    CRNFRAC_PETSC(DMGlobalToLocal(da, v, INSERT_VALUES, local));
    PetscScalar** view = nullptr;
    CRNFRAC_PETSC(DMDAVecGetArrayRead(da, local, &view));
    return view;
  }
  void release(const PetscScalar* const* view) {
    auto* v = const_cast<PetscScalar**>(view);
    CRNFRAC_PETSC(DMDAVecRestoreArrayRead(da, local, &v));
  }
};

// Marks every edge of the ghosted block crossed by a segment; counts the owned ones (each edge is
// owned with the node it starts from). Only the grid cells under each segment are visited.
std::int64_t ResistanceSolver::Impl::cut_edges(std::span<const Segment> cracks) {
  const ResistorGrid& g = grid;
  right.assign(static_cast<std::size_t>(gxm * gym), 1);
  up.assign(right.size(), 1);
  for (PetscInt j = gys; j < gys + gym; ++j)
    for (PetscInt i = gxs; i < gxs + gxm; ++i) {
      if (i + 1 >= g.nx) right[ghosted(i, j)] = 0;
      if (j + 1 >= g.ny) up[ghosted(i, j)] = 0;
    }
  auto index_range = [&](double lo, double hi, double origin, PetscInt first, PetscInt count) {
    const double f = std::floor((lo - origin) / g.spacing) - 1.0, l = std::ceil((hi - origin) / g.spacing) + 1.0;
    return std::pair<PetscInt, PetscInt>{static_cast<PetscInt>(std::clamp<double>(f, first, first + count)),
                                         static_cast<PetscInt>(std::clamp<double>(l + 1.0, first, first + count))};
  };
  for (const Segment& s : cracks) {
    if (s.a == s.b) continue;
    const auto [i0, i1] = index_range(std::min(s.a.x, s.b.x), std::max(s.a.x, s.b.x), g.origin.x, gxs, gxm);
    const auto [j0, j1] = index_range(std::min(s.a.y, s.b.y), std::max(s.a.y, s.b.y), g.origin.y, gys, gym);
    for (PetscInt j = j0; j < j1; ++j)
      for (PetscInt i = i0; i < i1; ++i) {
        const Vec2 node = g.node(i, j);
        std::uint8_t& r = right[ghosted(i, j)];
        if (r && crosses(s, node, g.node(i + 1, j), true)) r = 0;
        std::uint8_t& u = up[ghosted(i, j)];
        if (u && crosses(s, node, g.node(i, j + 1), false)) u = 0;
      }
  }
  std::int64_t removed = 0;
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      removed += (i + 1 < g.nx && !right[ghosted(i, j)]) + (j + 1 < g.ny && !up[ghosted(i, j)]);
    }
  std::int64_t total = 0;
  MPI_Allreduce(&removed, &total, 1, MPI_INT64_T, MPI_SUM, comm);
  return total;
}

// Potential to hold each owned node at (kFree for unknowns): bus bars at 1 and 0, a floating cluster
// (touching neither bar) at 0, so the reduced matrix stays SPD; when no path joins the bars, a
// cluster on one bar at that bar's potential, so no current flows at all. Clusters are found by union-find within each rank's block, then
// merged across blocks from the intact edges that leave each block (gathered on every rank).
std::vector<double> ResistanceSolver::Impl::pin_values(bool& connected) {
  DisjointSets<std::size_t> local_sets(static_cast<std::size_t>(xm * ym));
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      if (i + 1 < xs + xm && right[ghosted(i, j)]) local_sets.unite(owned(i, j), owned(i + 1, j));
      if (j + 1 < ys + ym && up[ghosted(i, j)]) local_sets.unite(owned(i, j), owned(i, j + 1));
    }
  for (PetscInt i = xs + 1; i < xs + xm; ++i) {  // each bus bar is one conductor
    if (owns_top()) local_sets.unite(owned(xs, grid.ny - 1), owned(i, grid.ny - 1));
    if (owns_bottom()) local_sets.unite(owned(xs, 0), owned(i, 0));
  }
  std::vector<std::int64_t> cluster(static_cast<std::size_t>(xm * ym), -1);  // local cluster of each node
  std::int64_t clusters = 0;
  for (std::size_t n = 0; n < cluster.size(); ++n) {
    const std::size_t root = local_sets.find(n);
    cluster[n] = root == n ? clusters++ : cluster[root];  // roots are the smallest member: seen first
  }
  std::int64_t offset = 0, total = 0;
  MPI_Exscan(&clusters, &offset, 1, MPI_INT64_T, MPI_SUM, comm);
  if (mpi_rank(comm) == 0) offset = 0;
  MPI_Allreduce(&clusters, &total, 1, MPI_INT64_T, MPI_SUM, comm);
  const std::int64_t top = total, bottom = total + 1;

  PetscScalar** out = nullptr;
  CRNFRAC_PETSC(DMDAVecGetArray(da, labels, &out));
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) out[j][i] = static_cast<PetscScalar>(offset + cluster[owned(i, j)]);
  CRNFRAC_PETSC(DMDAVecRestoreArray(da, labels, &out));
  const PetscScalar* const* label = ghosted_view(labels);
  std::vector<std::int64_t> links;  // pairs of global cluster labels joined by an edge
  auto link = [&links](std::int64_t p, std::int64_t q) { links.insert(links.end(), {p, q}); };
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      const auto mine = static_cast<std::int64_t>(label[j][i]);
      if (i + 1 == xs + xm && right[ghosted(i, j)]) link(mine, static_cast<std::int64_t>(label[j][i + 1]));
      if (j + 1 == ys + ym && up[ghosted(i, j)]) link(mine, static_cast<std::int64_t>(label[j + 1][i]));
    }
  release(label);
  if (owns_top()) link(top, offset + cluster[owned(xs, grid.ny - 1)]);
  if (owns_bottom()) link(bottom, offset + cluster[owned(xs, 0)]);

  const int ranks = mpi_size(comm);
  const int mine = static_cast<int>(links.size());
  std::vector<int> counts(ranks), displs(ranks, 0);
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  std::partial_sum(counts.begin(), counts.end() - 1, displs.begin() + 1);
  std::vector<std::int64_t> all(static_cast<std::size_t>(displs.back() + counts.back()));
  MPI_Allgatherv(links.data(), mine, MPI_INT64_T, all.data(), counts.data(), displs.data(), MPI_INT64_T, comm);

  std::vector<std::int64_t> keys = all;
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  auto key = [&keys](std::int64_t l) {
    return static_cast<std::size_t>(std::lower_bound(keys.begin(), keys.end(), l) - keys.begin());
  };
  DisjointSets<std::size_t> merged(keys.size());
  for (std::size_t k = 0; k < all.size(); k += 2) merged.unite(key(all[k]), key(all[k + 1]));
  const std::size_t top_root = merged.find(key(top)), bottom_root = merged.find(key(bottom));
  connected = top_root == bottom_root;

  std::vector<double> cluster_value(static_cast<std::size_t>(clusters), 0.0);
  for (std::int64_t c = 0; c < clusters; ++c) {
    const std::size_t k = key(offset + c);
    if (k == keys.size() || keys[k] != offset + c) continue;  // confined to this block, no bus bar
    const std::size_t root = merged.find(k);
    cluster_value[c] = root == top_root && root == bottom_root ? kFree : root == top_root ? 1.0 : 0.0;
  }
  std::vector<double> value(cluster.size());
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      const std::size_t n = owned(i, j);
      value[n] = j == grid.ny - 1 ? 1.0 : j == 0 ? 0.0 : cluster_value[cluster[n]];
    }
  return value;
}

// The Laplacian of the intact edges with the known potentials eliminated symmetrically (what
// MatZeroRowsColumns would produce): a known node's row is the identity, an unknown node keeps all
// incident conductances on its diagonal and moves its known neighbours to the right-hand side. The
// matrix keeps the whole star stencil (cut and eliminated couplings are stored zeros), so its nonzero
// pattern never changes; only rows whose values changed are set again, and the multigrid's Galerkin
// coarse operators are recomputed in place.
void ResistanceSolver::Impl::assemble() {
  const PetscScalar* const* known = ghosted_view(fixed);
  PetscScalar** rhs = nullptr;
  CRNFRAC_PETSC(DMDAVecGetArray(da, b, &rhs));
  rows.resize(static_cast<std::size_t>(xm * ym));
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      const std::array<std::array<PetscInt, 2>, 4> neighbours{{{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}}};
      const std::array<bool, 4> inside{i > 0, i + 1 < grid.nx, j > 0, j + 1 < grid.ny};
      const std::array<bool, 4> intact{i > 0 && right[ghosted(i - 1, j)] != 0, right[ghosted(i, j)] != 0,
                                       j > 0 && up[ghosted(i, j - 1)] != 0, up[ghosted(i, j)] != 0};
      Row row{};
      rhs[j][i] = 0.0;
      if (known[j][i] != kFree) {
        row[0] = 1;
        rhs[j][i] = known[j][i];
      } else {
        for (std::size_t k = 0; k < 4; ++k) {
          if (!intact[k]) continue;
          const auto [ni, nj] = neighbours[k];
          ++row[0];
          if (known[nj][ni] != kFree) {
            rhs[j][i] += known[nj][ni];
          } else {
            row[k + 1] = -1;
          }
        }
      }
      Row& previous = rows[owned(i, j)];
      if (assembled && row == previous) continue;
      previous = row;
      std::array<MatStencil, 5> cols{};
      std::array<PetscScalar, 5> vals{};
      cols[0].i = i, cols[0].j = j;
      vals[0] = row[0];
      PetscInt n = 1;
      for (std::size_t k = 0; k < 4; ++k) {
        if (!inside[k]) continue;
        cols[n].i = neighbours[k][0], cols[n].j = neighbours[k][1];
        vals[n++] = row[k + 1];
      }
      CRNFRAC_PETSC(MatSetValuesStencil(A, 1, cols.data(), n, cols.data(), vals.data(), INSERT_VALUES));
    }
  CRNFRAC_PETSC(DMDAVecRestoreArray(da, b, &rhs));
  release(known);
  CRNFRAC_PETSC(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  CRNFRAC_PETSC(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
  if (!assembled) {
    CRNFRAC_PETSC(MatSetOption(A, MAT_NEW_NONZERO_LOCATION_ERR, PETSC_TRUE));
    CRNFRAC_PETSC(MatSetOption(A, MAT_SYMMETRIC, PETSC_TRUE));
    CRNFRAC_PETSC(MatSetOption(A, MAT_SPD, PETSC_TRUE));
    assembled = true;
  }
}

// The currents through the intact vertical edges leaving each bus bar (the bars' own edges carry
// none) and the power dissipated at unit voltage, the sum of (V_a - V_b)^2 over the intact edges.
// All three equal 1 / R once solved; the power is what R comes from, because it is stationary at the
// solution (the potential minimises it): its error is quadratic in the potential's, the currents'
// only linear, so R = 1 / power reaches a given accuracy at a much looser solver tolerance.
void ResistanceSolver::Impl::measure(ResistanceResult& r) {
  const PetscScalar* const* v = ghosted_view(x);
  double mine[3] = {0.0, 0.0, 0.0};
  for (PetscInt i = xs; i < xs + xm; ++i) {
    if (owns_top() && up[ghosted(i, grid.ny - 2)]) mine[0] += 1.0 - v[grid.ny - 2][i];
    if (owns_bottom() && up[ghosted(i, 0)]) mine[1] += v[1][i];
  }
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      if (right[ghosted(i, j)]) mine[2] += (v[j][i + 1] - v[j][i]) * (v[j][i + 1] - v[j][i]);
      if (up[ghosted(i, j)]) mine[2] += (v[j + 1][i] - v[j][i]) * (v[j + 1][i] - v[j][i]);
    }
  release(v);
  double sum[3] = {0.0, 0.0, 0.0};
  MPI_Allreduce(mine, sum, 3, MPI_DOUBLE, MPI_SUM, comm);
  r.current_top = sum[0];
  r.current_bottom = sum[1];
  r.resistance = 1.0 / sum[2];
}

void ResistanceSolver::Impl::gather(Vec v) {
  CRNFRAC_PETSC(DMDAGlobalToNaturalBegin(da, v, INSERT_VALUES, natural));
  CRNFRAC_PETSC(DMDAGlobalToNaturalEnd(da, v, INSERT_VALUES, natural));
  CRNFRAC_PETSC(VecScatterBegin(to_first, natural, gathered, INSERT_VALUES, SCATTER_FORWARD));
  CRNFRAC_PETSC(VecScatterEnd(to_first, natural, gathered, INSERT_VALUES, SCATTER_FORWARD));
}

void ResistanceSolver::Impl::scatter(Vec v) {
  CRNFRAC_PETSC(VecScatterBegin(to_first, gathered, natural, INSERT_VALUES, SCATTER_REVERSE));
  CRNFRAC_PETSC(VecScatterEnd(to_first, gathered, natural, INSERT_VALUES, SCATTER_REVERSE));
  CRNFRAC_PETSC(DMDANaturalToGlobalBegin(da, natural, INSERT_VALUES, v));
  CRNFRAC_PETSC(DMDANaturalToGlobalEnd(da, natural, INSERT_VALUES, v));
}

// The preconditioner z = A^-1 r with the factor: the first rank solves for the interior nodes
// (the held ones have identity rows there too), the bars' rows are the identity.
PetscErrorCode ResistanceSolver::Impl::apply_factor(PC pc, Vec r, Vec z) {
  void* context = nullptr;
  PetscCall(PCShellGetContext(pc, &context));
  auto& m = *static_cast<Impl*>(context);
  try {
    m.gather(r);
    if (m.factor) {
      PetscScalar* all = nullptr;
      CRNFRAC_PETSC(VecGetArray(m.gathered, &all));
      const auto interior = static_cast<std::size_t>(m.grid.nx) * static_cast<std::size_t>(m.grid.ny - 2);
      m.factor->apply_inverse(std::span<double>(all + m.grid.nx, interior));
      CRNFRAC_PETSC(VecRestoreArray(m.gathered, &all));
    }
    m.scatter(z);
  } catch (const std::exception&) {
    return PETSC_ERR_LIB;
  }
  return 0;
}

void ResistanceSolver::Impl::use_factor(PC pc) {
  factored = true;
  if (mpi_rank(comm) == 0) factor = std::make_unique<GridCholesky>(grid.nx, grid.ny);
  CRNFRAC_PETSC(DMDACreateNaturalVector(da, &natural));
  CRNFRAC_PETSC(VecScatterCreateToZero(natural, &to_first, &gathered));
  CRNFRAC_PETSC(PCSetType(pc, PCSHELL));
  CRNFRAC_PETSC(PCShellSetContext(pc, this));
  CRNFRAC_PETSC(PCShellSetApply(pc, apply_factor));
  CRNFRAC_PETSC(PCShellSetName(pc, "crnfrac GridCholesky: exact LDL' factor of the cut grid, updated edge by edge"));
}

// Brings the factor (first rank) to the cut edges and held nodes of this solve, from the flags of
// every node gathered in natural order, so the factor, and R, do not depend on the rank count.
// Returns the conductance between the bars, on every rank.
double ResistanceSolver::Impl::update_factor(const std::vector<double>& value, ResistanceResult& r) {
  PetscScalar** out = nullptr;
  CRNFRAC_PETSC(DMDAVecGetArray(da, labels, &out));
  for (PetscInt j = ys; j < ys + ym; ++j)
    for (PetscInt i = xs; i < xs + xm; ++i) {
      const bool held = j > 0 && j + 1 < grid.ny && value[owned(i, j)] != kFree;
      out[j][i] = (right[ghosted(i, j)] ? GridCholesky::kRightIntact : 0) | (up[ghosted(i, j)] ? GridCholesky::kUpIntact : 0) |
                  (held ? GridCholesky::kHeld : 0);
    }
  CRNFRAC_PETSC(DMDAVecRestoreArray(da, labels, &out));
  gather(labels);
  double result[3] = {0.0, 0.0, 0.0};  // conductance, rank-1 updates, factorisations
  if (factor) {
    const PetscScalar* all = nullptr;
    CRNFRAC_PETSC(VecGetArrayRead(gathered, &all));
    PetscInt count = 0;
    CRNFRAC_PETSC(VecGetLocalSize(gathered, &count));
    std::vector<std::uint8_t> flags(static_cast<std::size_t>(count));
    for (std::size_t k = 0; k < flags.size(); ++k) flags[k] = static_cast<std::uint8_t>(all[k]);
    CRNFRAC_PETSC(VecRestoreArrayRead(gathered, &all));
    const std::int64_t updates = factor->rank_one_modifications();
    const int factorisations = factor->factorisations();
    factor->set_state(flags);
    result[0] = factor->conductance();
    result[1] = static_cast<double>(factor->rank_one_modifications() - updates);
    result[2] = factor->factorisations() - factorisations;
  }
  MPI_Bcast(result, 3, MPI_DOUBLE, 0, comm);
  r.factor_updates = static_cast<std::int64_t>(result[1]);
  r.factorisations = static_cast<int>(result[2]);
  return result[0];
}

ResistanceSolver::ResistanceSolver(MPI_Comm comm, const ResistorGrid& grid, const std::string& options_prefix)
    : impl_(std::make_unique<Impl>()) {
  if (grid.nx < 1 || grid.ny < 2 || !(grid.spacing > 0.0))
    throw InputError(fmt::format("resistor grid: {} x {} nodes of spacing {}: need >= 1 x 2 nodes, spacing > 0",
                                 grid.nx, grid.ny, grid.spacing));
  petsc_initialize();
  Impl& m = *impl_;
  m.comm = comm;
  m.grid = grid;
  m.prefix = options_prefix;
  CRNFRAC_PETSC(DMDACreate2d(comm, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DMDA_STENCIL_STAR, grid.nx, grid.ny,
                             PETSC_DECIDE, PETSC_DECIDE, 1, 1, nullptr, nullptr, &m.da));
  CRNFRAC_PETSC(DMSetUp(m.da));
  CRNFRAC_PETSC(DMDAGetCorners(m.da, &m.xs, &m.ys, nullptr, &m.xm, &m.ym, nullptr));
  CRNFRAC_PETSC(DMDAGetGhostCorners(m.da, &m.gxs, &m.gys, nullptr, &m.gxm, &m.gym, nullptr));
  CRNFRAC_PETSC(DMCreateMatrix(m.da, &m.A));
  CRNFRAC_PETSC(DMCreateGlobalVector(m.da, &m.x));
  CRNFRAC_PETSC(VecSet(m.x, 0.0));
  CRNFRAC_PETSC(VecDuplicate(m.x, &m.b));
  CRNFRAC_PETSC(VecDuplicate(m.x, &m.fixed));
  CRNFRAC_PETSC(VecDuplicate(m.x, &m.labels));
  CRNFRAC_PETSC(DMCreateLocalVector(m.da, &m.local));
  CRNFRAC_PETSC(KSPCreate(comm, &m.ksp));
  CRNFRAC_PETSC(KSPSetOptionsPrefix(m.ksp, options_prefix.c_str()));
  CRNFRAC_PETSC(KSPSetType(m.ksp, KSPCG));
  PC pc = nullptr;
  CRNFRAC_PETSC(KSPGetPC(m.ksp, &pc));
  // The updated factor (shell) or the multigrid that sees the cuts (mg) are crnfrac's own; any other
  // -res_pc_type (hypre: BoomerAMG) is PETSc's (docs/resistance.md, Solve).
  char type[64] = "";
  PetscBool chosen = PETSC_FALSE;
  check_options(PetscOptionsGetString(nullptr, options_prefix.c_str(), "-pc_type", type, sizeof type, &chosen),
                options_prefix);
  const std::int64_t nodes = std::int64_t{grid.nx} * grid.ny;
  const std::string pc_type = chosen ? type : nodes <= kFactorNodes ? PCSHELL : PCMG;
  if (pc_type == PCSHELL) {
    m.use_factor(pc);
  } else if (pc_type == PCMG) {
    m.multigrid = std::make_unique<CutMultigrid>(m.da);
    m.multigrid->configure(pc);
  }
  // R comes from the dissipated power, whose relative error is about the square of the natural
  // residual's: rtol 5e-8 gives R to about 1e-11 (docs/resistance.md, Solve).
  CRNFRAC_PETSC(KSPSetNormType(m.ksp, KSP_NORM_NATURAL));
  CRNFRAC_PETSC(KSPSetTolerances(m.ksp, 5e-8, PETSC_DEFAULT, PETSC_DEFAULT, 10000));
  CRNFRAC_PETSC(KSPSetInitialGuessNonzero(m.ksp, PETSC_TRUE));
  check_options(KSPSetFromOptions(m.ksp), options_prefix);
}

ResistanceSolver::~ResistanceSolver() {
  Impl& m = *impl_;
  KSPDestroy(&m.ksp);
  m.multigrid.reset();
  m.factor.reset();
  VecScatterDestroy(&m.to_first);
  for (Vec* v : {&m.x, &m.b, &m.fixed, &m.labels, &m.local, &m.natural, &m.gathered}) VecDestroy(v);
  MatDestroy(&m.A);
  DMDestroy(&m.da);
}

const ResistorGrid& ResistanceSolver::grid() const { return impl_->grid; }

ResistanceResult ResistanceSolver::solve(std::span<const Segment> cracks, Output output) {
  Impl& m = *impl_;
  ResistanceResult r;
  r.intact_resistance = m.grid.intact_resistance();
  r.removed_edges = m.cut_edges(cracks);
  const std::vector<double> value = m.pin_values(r.connected);

  std::int64_t counts[2] = {0, 0};  // pinned, unknown
  PetscScalar** out = nullptr;
  CRNFRAC_PETSC(DMDAVecGetArray(m.da, m.fixed, &out));
  for (PetscInt j = m.ys; j < m.ys + m.ym; ++j)
    for (PetscInt i = m.xs; i < m.xs + m.xm; ++i) {
      const double v = value[m.owned(i, j)];
      out[j][i] = v;
      if (j > 0 && j + 1 < m.grid.ny) ++counts[v == kFree ? 1 : 0];
    }
  CRNFRAC_PETSC(DMDAVecRestoreArray(m.da, m.fixed, &out));
  std::int64_t totals[2] = {0, 0};
  MPI_Allreduce(counts, totals, 2, MPI_INT64_T, MPI_SUM, m.comm);
  r.pinned_nodes = totals[0];

  if (!r.connected) {  // an expected outcome of a crack that has run through
    r.resistance = std::numeric_limits<double>::infinity();
    r.converged_reason = "NO_PATH_BETWEEN_BUS_BARS";
    return r;
  }
  if (totals[1] == 0) {  // every node is on a bus bar
    CRNFRAC_PETSC(VecCopy(m.fixed, m.x));
    r.converged_reason = "NO_UNKNOWNS";
  } else {
    const double setup_start = MPI_Wtime();
    if (m.factored) {
      const double conductance = m.update_factor(value, r);
      if (output == Output::resistance) {
        r.setup_seconds = MPI_Wtime() - setup_start;
        r.resistance = 1.0 / conductance;
        r.current_top = r.current_bottom = conductance;
        r.converged_reason = "SCHUR_COMPLEMENT_OF_THE_FACTOR";
        return r;
      }
    }
    m.assemble();
    CRNFRAC_PETSC(KSPSetOperators(m.ksp, m.A, m.A));
    PC pc = nullptr;
    PetscBool own_multigrid = PETSC_FALSE;
    CRNFRAC_PETSC(KSPGetPC(m.ksp, &pc));
    CRNFRAC_PETSC(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(pc), PCMG, &own_multigrid));
    if (own_multigrid) m.multigrid->update(pc, m.A);
    CRNFRAC_PETSC(KSPSetUp(m.ksp));
    r.setup_seconds = MPI_Wtime() - setup_start;
    CRNFRAC_PETSC(KSPSolve(m.ksp, m.b, m.x));
    KSPConvergedReason reason{};
    PetscInt iterations = 0;
    CRNFRAC_PETSC(KSPGetConvergedReason(m.ksp, &reason));
    CRNFRAC_PETSC(KSPGetIterationNumber(m.ksp, &iterations));
    r.iterations = static_cast<int>(iterations);
    r.converged_reason = KSPConvergedReasons[reason];
    if (reason < 0)
      throw std::runtime_error(fmt::format("resistance: the -{} KSP solve failed ({}) after {} iterations", m.prefix,
                                           r.converged_reason, r.iterations));
    // The known potentials exactly, not as solved (their identity rows converge like the rest), so
    // that the power's error stays quadratic in the unknowns' error.
    CRNFRAC_PETSC(DMDAVecGetArray(m.da, m.x, &out));
    for (PetscInt j = m.ys; j < m.ys + m.ym; ++j)
      for (PetscInt i = m.xs; i < m.xs + m.xm; ++i)
        if (value[m.owned(i, j)] != kFree) out[j][i] = value[m.owned(i, j)];
    CRNFRAC_PETSC(DMDAVecRestoreArray(m.da, m.x, &out));
  }
  m.measure(r);
  return r;
}

double default_grid_spacing(const Network& reference) {
  if (reference.bond_count() == 0) throw InputError("resistance: the sample has no bonds");
  return 0.5 * mean_bond_length(reference);
}

ResistanceHistory resistance_history(MPI_Comm comm, const Network& reference, std::span<const double> break_time,
                                     std::span<const double> times, CutRule rule) {
  const double start = MPI_Wtime(), cpu_start = process_cpu_seconds();
  ResistanceHistory h;
  h.grid = grid_covering(reference.position, default_grid_spacing(reference));
  h.intact_resistance = h.grid.intact_resistance();
  const std::vector<Segment> per_bond = bond_segments(reference, rule);
  std::vector<std::int32_t> by_time(break_time.size());
  std::iota(by_time.begin(), by_time.end(), 0);
  std::stable_sort(by_time.begin(), by_time.end(), [&](std::int32_t a, std::int32_t b) { return break_time[a] < break_time[b]; });
  ResistanceSolver solver(comm, h.grid);
  std::size_t broken = 0, solved_at = 0;
  double r = NAN;
  for (double t : times) {
    while (broken < by_time.size() && break_time[by_time[broken]] <= t) ++broken;
    if (std::isnan(r) || broken != solved_at) {
      const ResistanceResult solved = solver.solve(crack_segments(reference, per_bond, std::span(by_time).first(broken)),
                                                   ResistanceSolver::Output::resistance);
      r = solved.resistance;
      solved_at = broken;
      ++h.solves;
      h.iterations += solved.iterations;
      h.factor_updates += solved.factor_updates;
      h.factorisations += solved.factorisations;
      h.setup_seconds += solved.setup_seconds;
    }
    h.time.push_back(t);
    h.resistance.push_back(r);
  }
  double cost[3] = {h.setup_seconds, MPI_Wtime() - start, process_cpu_seconds() - cpu_start};
  MPI_Allreduce(MPI_IN_PLACE, cost, 3, MPI_DOUBLE, MPI_MAX, comm);
  h.setup_seconds = cost[0], h.seconds = cost[1], h.cpu_seconds = cost[2];
  return h;
}

}  // namespace crnfrac
