#pragma once
// Electrical resistance of a conducting layer glued to the sample (docs/model.md, The resistor grid): a square
// resistor grid in reference coordinates, unit conductance per edge, bus bars V = 1 on the top row
// and V = 0 on the bottom row. Every grid edge that crosses a crack segment (one per broken bond) is
// removed; the Laplace problem is solved with PETSc (DMDA + KSP) on the ranks of a communicator and
// R = 1 / (power dissipated at unit voltage). docs/resistance.md describes model and options.
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "crnfrac/network.hpp"
#include "crnfrac/vec2.hpp"

namespace crnfrac {

// PETSc lifetime. petsc_initialize() is collective on MPI_COMM_WORLD, must follow MPI_Init and is a
// no-op once PETSc runs (every ResistanceSolver calls it). It reads PETSC_OPTIONS and petscrc files
// and installs no signal handler. petsc_finalize() must precede MPI_Finalize; it is a no-op unless
// petsc_initialize() started PETSc.
// The first message of the last PETSc error (PETSc prints no traceback once crnfrac runs it).
std::string petsc_error_message();
void petsc_initialize();
void petsc_finalize();

// Nodes (i, j) at origin + spacing * (i, j), 0 <= i < nx, 0 <= j < ny; row ny - 1 is the top bus bar.
struct ResistorGrid {
  Vec2 origin{0.0, 0.0};
  double spacing = 1.0;
  int nx = 2, ny = 2;

  Vec2 node(int i, int j) const { return {origin.x + i * spacing, origin.y + j * spacing}; }
  // nx parallel columns of ny - 1 unit resistors in series.
  double intact_resistance() const { return static_cast<double>(ny - 1) / nx; }
};

// The smallest grid of this spacing covering the bounding box of `points`, centred on it, with at
// least 2 rows and 1 column. Throws InputError for spacing <= 0 or no points.
ResistorGrid grid_covering(std::span<const Vec2> points, double spacing);

struct Segment {
  Vec2 a, b;
};

// How a broken bond cuts the layer. dual: the bond's dual edge, the segment joining the centroids
// (vertex means) of the two rings sharing it (find_rings), so consecutive broken bonds form a closed
// barrier; a bond on the sample's edge, with a ring on one side only, gets that segment mirrored
// through its midpoint. bisector: the bond's perpendicular bisector of length sqrt(3) |bond| through
// its midpoint (the dual edge of a perfect honeycomb, without ring analysis). literal: the bond
// segment itself (cannot cut current running parallel to the bond).
enum class CutRule { dual, bisector, literal };

// The crack segment of every bond of the reference network (index = bond), in reference coordinates
// and starting near the bond's first atom.
std::vector<Segment> bond_segments(const Network& reference, CutRule rule);

// The segments of the broken bonds out of `per_bond` (from bond_segments); in a box periodic along x,
// each is followed by its images at -Lx and +Lx, so cuts at the periodic seam reach both sides of
// the grid. Throws InputError for an index out of range.
std::vector<Segment> crack_segments(const Network& reference, std::span<const Segment> per_bond,
                                    std::span<const std::int32_t> broken);
// Convenience for one-off use: bond_segments(reference, rule), then the above.
std::vector<Segment> crack_segments(const Network& reference, std::span<const std::int32_t> broken, CutRule rule);

// Bonds crossing the line y = y_cut whose midpoint has x < x_end: a straight crack from the left.
std::vector<std::int32_t> straight_cut_bonds(const Network& reference, double y_cut, double x_end);

struct ResistanceResult {
  double resistance = 0;         // 1 / dissipated power at unit voltage; +infinity when no path joins the bus bars
  double intact_resistance = 0;  // R0 of the same grid without cuts
  double current_top = 0;        // out of the top bus bar at unit voltage (1 / R to solver tolerance)
  double current_bottom = 0;     // into the bottom bus bar (likewise)
  bool connected = false;        // some path of intact edges joins the bus bars
  int iterations = 0;            // KSP iterations (0 when nothing was solved, or R came from the factor)
  double setup_seconds = 0;      // wall time of the preconditioner setup (factor update or multigrid, KSPSetUp), this rank
  std::int64_t factor_updates = 0;  // rank-1 updates and downdates of the factor by this solve
  int factorisations = 0;           // new factorisations by this solve (0 or 1)
  std::string converged_reason;  // KSPConvergedReason name, or why no solve was needed
  std::int64_t removed_edges = 0;
  std::int64_t pinned_nodes = 0;  // not connected to both bus bars, held at their bus bar's V (or 0)

  double relative() const { return resistance / intact_resistance; }
};

// A resistor grid distributed over the ranks of `comm` (a PETSc DMDA) with its matrix and solver,
// reused from solve to solve; the previous potential is the next initial guess. PETSc options with
// `options_prefix` (default -res_) override the defaults: CG preconditioned by an exact LDL' factor
// of the cut grid held on the first rank and updated edge by edge (GridCholesky, -res_pc_type shell;
// the default up to kFactorNodes nodes), else by a multigrid whose interpolation sees the cuts
// (CutMultigrid, -res_pc_type mg; -res_pc_type hypre gives BoomerAMG), rtol 5e-8 on the natural
// residual norm, which gives R to about 1e-11 (R comes from the power, whose error is quadratic in
// the potential's).
class ResistanceSolver {
public:
  // Grids of more nodes get the multigrid by default: there the serial factor's memory (about
  // 0.6 kB per node, growing as log nodes) and time (as nodes^1.5) stop paying, and the round-off of
  // R read off the factor (1.8e-11 on an intact 700 x 700 grid, growing with R / R0) nears 1e-10.
  static constexpr std::int64_t kFactorNodes = std::int64_t{1} << 19;
  // What solve() must produce: the potential (currents, R from the dissipated power) or R only,
  // which the factor gives without a solve (its last pivot is the conductance between the bars).
  enum class Output { potential, resistance };

  ResistanceSolver(MPI_Comm comm, const ResistorGrid& grid, const std::string& options_prefix = "res_");
  ~ResistanceSolver();
  ResistanceSolver(const ResistanceSolver&) = delete;
  ResistanceSolver& operator=(const ResistanceSolver&) = delete;

  const ResistorGrid& grid() const;

  // Collective: every rank passes the same segments. Throws std::runtime_error if the KSP diverges.
  // With Output::resistance and the factor as preconditioner, R is the factor's Schur complement
  // onto the top bar (no KSP solve; both currents are set to 1 / R); otherwise as Output::potential.
  ResistanceResult solve(std::span<const Segment> cracks, Output output = Output::potential);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The default grid spacing: half the mean bond length of the reference network (a/2 for the
// honeycomb).
double default_grid_spacing(const Network& reference);

// R(t) of a fracture run, from its break history: at each of `times` (ascending) the layer over
// the reference network, cut by the bonds broken by then (break_time <= t; the seed has 0). The
// layer only changes when bonds break, so it is solved only at times whose broken set differs from
// the previous one. Collective on `comm`; every rank passes the same arrays.
struct ResistanceHistory {
  ResistorGrid grid;
  std::vector<double> time, resistance;  // +infinity once no path joins the bus bars
  double intact_resistance = 0;
  int solves = 0;
  // Cost, each the maximum over the ranks: KSP iterations, rank-1 factor updates and new
  // factorisations summed over the solves (the factor's R needs no KSP iterations); wall seconds of
  // the preconditioner setups and of the whole series (grid, crack segments, solves); CPU seconds
  // of the whole series in this process.
  std::int64_t iterations = 0, factor_updates = 0;
  int factorisations = 0;
  double setup_seconds = 0, seconds = 0, cpu_seconds = 0;
};
ResistanceHistory resistance_history(MPI_Comm comm, const Network& reference, std::span<const double> break_time,
                                     std::span<const double> times, CutRule rule = CutRule::dual);

}  // namespace crnfrac
