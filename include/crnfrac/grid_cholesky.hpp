#pragma once
// Exact LDL' factor (CHOLMOD, simplicial) of the resistor grid's conductance matrix, kept up to date
// from one broken set to the next by rank-1 updates and downdates, one per changed edge or diagonal
// entry, instead of a new factorisation. Serial: the ResistanceSolver keeps it on one rank.
//
// The matrix: one unknown per node of the rows 1 .. ny - 2 and, last, the top bus bar as ONE
// unknown node T (a single conductor); the bottom bar is ground. An intact edge joining two free
// unknowns (T included) adds the 2 x 2 Laplacian of a unit conductance, an intact edge from a free
// unknown to ground adds 1 to its diagonal, a held node (a floating island) has the identity row. T
// is eliminated last, so its pivot is the Schur complement onto T: the conductance between the bars,
// 1 / R, with no solve at all. The leading block (T left out) is the potential problem with both bars
// held, which apply_inverse() solves (docs/resistance.md, Solve).
#include <cstdint>
#include <memory>
#include <span>

namespace crnfrac {

class GridCholesky {
public:
  // The node flags of a state, natural order k = j * nx + i over the whole grid (bars included).
  static constexpr std::uint8_t kRightIntact = 1, kUpIntact = 2, kHeld = 4;

  GridCholesky(int nx, int ny);
  ~GridCholesky();
  GridCholesky(const GridCholesky&) = delete;
  GridCholesky& operator=(const GridCholesky&) = delete;

  // Makes the factor that of the state `flags` (nx * ny entries of the bits above; edges leaving the
  // grid and the bars' own edges are ignored). Every free cluster must reach ground (directly or
  // through T), which holds whenever a path of intact edges joins the bars. The first call, and any
  // whose change would cost more rank-1 modifications than a new factorisation, factorises anew.
  void set_state(std::span<const std::uint8_t> flags);

  // The conductance between the bus bars at unit voltage: the pivot of T.
  double conductance() const;

  // x = A^-1 x for the potential problem with both bars held (the leading block): `x` holds one
  // value per interior node, natural order (j - 1) * nx + i.
  void apply_inverse(std::span<double> x) const;

  std::int64_t rank_one_modifications() const;  // updates and downdates applied so far
  int factorisations() const;                   // new numeric factorisations so far

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace crnfrac
