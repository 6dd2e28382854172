#include "crnfrac/grid_cholesky.hpp"

#include <cholmod.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace crnfrac {

namespace {

// Nested dissection of the box [i0, i1) x [j0, j1) by grid lines (halving the longer side, the
// separator numbered after both halves), natural order in boxes of at most 16 nodes: a fill within
// 1.4 of METIS's on these grids at no ordering cost.
void dissect(int i0, int i1, int j0, int j1, int nx, std::vector<int>& order) {
  const int w = i1 - i0, h = j1 - j0;
  if (w <= 0 || h <= 0) return;
  if (w * h <= 16 || (w < 3 && h < 3)) {
    for (int j = j0; j < j1; ++j)
      for (int i = i0; i < i1; ++i) order.push_back((j - 1) * nx + i);
    return;
  }
  if (w >= h) {
    const int mid = i0 + w / 2;
    dissect(i0, mid, j0, j1, nx, order);
    dissect(mid + 1, i1, j0, j1, nx, order);
    for (int j = j0; j < j1; ++j) order.push_back((j - 1) * nx + mid);
  } else {
    const int mid = j0 + h / 2;
    dissect(i0, i1, j0, mid, nx, order);
    dissect(i0, i1, mid + 1, j1, nx, order);
    for (int i = i0; i < i1; ++i) order.push_back((mid - 1) * nx + i);
  }
}

}  // namespace

struct GridCholesky::Impl {
  int nx = 0, ny = 0;
  int n = 0;  // unknowns: the interior nodes, then T
  int top = 0;  // T's index, n - 1
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  std::vector<int> order, position;  // elimination order and its inverse
  std::vector<std::uint8_t> state;    // the flags the factor is of (empty before the first)
  std::vector<int> diagonal;          // the diagonal term of each unknown in that state
  std::int64_t modifications = 0, since_factorisation = 0;
  int factorisations = 0;

  // Unknown of grid node (i, j): -1 for the bottom bar (ground), T for the top bar.
  int unknown(int i, int j) const { return j == 0 ? -1 : j == ny - 1 ? top : (j - 1) * nx + i; }
  bool free(std::span<const std::uint8_t> flags, int i, int j) const {
    return j == ny - 1 || (j > 0 && !(flags[static_cast<std::size_t>(j) * nx + i] & kHeld));
  }
  // The edge from (i, j) to its right (up) neighbour conducts between two free unknowns.
  bool coupled(std::span<const std::uint8_t> flags, int i, int j, bool right) const;
  int diagonal_term(std::span<const std::uint8_t> flags, int i, int j) const;  // interior node (i, j)
  int top_diagonal_term(std::span<const std::uint8_t> flags) const;
  std::vector<int> diagonal_terms(std::span<const std::uint8_t> flags) const;
  void check(const char* what) const {
    if (common.status != CHOLMOD_OK)
      throw std::runtime_error(fmt::format("resistance: CHOLMOD {} failed (status {})", what, common.status));
  }
  void factorise(std::span<const std::uint8_t> flags);
  void modify(std::span<const std::uint8_t> flags);
  void updown(bool update, const std::vector<std::array<int, 2>>& edges, const std::vector<std::pair<int, double>>& diag);
};

bool GridCholesky::Impl::coupled(std::span<const std::uint8_t> flags, int i, int j, bool right) const {
  const std::uint8_t f = flags[static_cast<std::size_t>(j) * nx + i];
  if (right) return i + 1 < nx && j > 0 && j + 1 < ny && (f & kRightIntact) && free(flags, i, j) && free(flags, i + 1, j);
  return j + 1 < ny && j > 0 && (f & kUpIntact) && free(flags, i, j) && free(flags, i, j + 1);
}

// The diagonal beyond the coupled edges: 1 for a held node (identity row), else the intact edges to
// ground or to held nodes (their potential is known, so they only add to the diagonal).
int GridCholesky::Impl::diagonal_term(std::span<const std::uint8_t> flags, int i, int j) const {
  const std::size_t k = static_cast<std::size_t>(j) * nx + i;
  if (flags[k] & kHeld) return 1;
  int d = 0;
  if (i > 0 && (flags[k - 1] & kRightIntact) && !free(flags, i - 1, j)) ++d;
  if (i + 1 < nx && (flags[k] & kRightIntact) && !free(flags, i + 1, j)) ++d;
  if ((flags[k - nx] & kUpIntact) && !free(flags, i, j - 1)) ++d;
  if ((flags[k] & kUpIntact) && !free(flags, i, j + 1)) ++d;
  return d;
}

// T's: the intact edges into the top bar from held nodes (from ground when ny = 2).
int GridCholesky::Impl::top_diagonal_term(std::span<const std::uint8_t> flags) const {
  int d = 0;
  for (int i = 0; i < nx; ++i)
    if ((flags[static_cast<std::size_t>(ny - 2) * nx + i] & kUpIntact) && !free(flags, i, ny - 2)) ++d;
  return d;
}

std::vector<int> GridCholesky::Impl::diagonal_terms(std::span<const std::uint8_t> flags) const {
  std::vector<int> d(static_cast<std::size_t>(n), 0);
  for (int j = 1; j + 1 < ny; ++j)
    for (int i = 0; i < nx; ++i) d[static_cast<std::size_t>(unknown(i, j))] = diagonal_term(flags, i, j);
  d[static_cast<std::size_t>(top)] = top_diagonal_term(flags);
  return d;
}

GridCholesky::GridCholesky(int nx, int ny) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.nx = nx, m.ny = ny;
  m.n = nx * (ny - 2) + 1;
  m.top = m.n - 1;
  cholmod_start(&m.common);
  m.common.error_handler = nullptr;
  m.common.nmethods = 1;
  m.common.method[0].ordering = CHOLMOD_GIVEN;
  m.common.postorder = 0;  // keep T last
  m.common.supernodal = CHOLMOD_SIMPLICIAL;
  m.common.final_ll = 0;  // LDL': what the updates and downdates work on
  m.common.grow1 = 1.0;   // no spare room per column: the pattern of the intact grid never grows
  m.common.grow2 = 0;
  dissect(0, nx, 1, ny - 1, nx, m.order);
  m.order.push_back(m.top);
  m.position.resize(m.order.size());
  for (std::size_t k = 0; k < m.order.size(); ++k) m.position[static_cast<std::size_t>(m.order[k])] = static_cast<int>(k);
}

GridCholesky::~GridCholesky() {
  cholmod_free_factor(&impl_->factor, &impl_->common);
  cholmod_finish(&impl_->common);
}

// A new symbolic and numeric factorisation of the matrix of `flags`, its pattern that of the intact
// grid (cut couplings stored as zeros) so that later modifications stay within it.
void GridCholesky::Impl::factorise(std::span<const std::uint8_t> flags) {
  diagonal = diagonal_terms(flags);
  std::vector<int> p(static_cast<std::size_t>(n) + 1), rows;
  std::vector<double> values;
  rows.reserve(static_cast<std::size_t>(3 * n));
  values.reserve(rows.capacity());
  std::vector<double> diag(diagonal.begin(), diagonal.end());
  for (int j = 1; j + 1 < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = unknown(i, j);
      const bool right = coupled(flags, i, j, true), up = coupled(flags, i, j, false);
      diag[static_cast<std::size_t>(a)] += right + up;
      if (right) diag[static_cast<std::size_t>(a) + 1] += 1;
      if (up) diag[static_cast<std::size_t>(unknown(i, j + 1))] += 1;
    }
  for (int a = 0; a < n; ++a) {  // lower triangle, column a: the diagonal, right, up neighbours
    p[static_cast<std::size_t>(a)] = static_cast<int>(rows.size());
    rows.push_back(a);
    values.push_back(diag[static_cast<std::size_t>(a)]);
    if (a == top) continue;
    const int i = a % nx, j = a / nx + 1;
    if (i + 1 < nx) {
      rows.push_back(a + 1);
      values.push_back(coupled(flags, i, j, true) ? -1.0 : 0.0);
    }
    rows.push_back(unknown(i, j + 1));
    values.push_back(coupled(flags, i, j, false) ? -1.0 : 0.0);
  }
  p.back() = static_cast<int>(rows.size());
  cholmod_sparse A{};
  A.nrow = A.ncol = static_cast<std::size_t>(n);
  A.nzmax = rows.size();
  A.p = p.data(), A.i = rows.data(), A.x = values.data();
  A.stype = -1, A.itype = CHOLMOD_INT, A.xtype = CHOLMOD_REAL, A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1, A.packed = 1;
  cholmod_free_factor(&factor, &common);
  factor = cholmod_analyze_p(&A, order.data(), nullptr, 0, &common);
  check("analysis");
  cholmod_factorize(&A, factor, &common);
  check("factorisation");
  if (static_cast<int*>(factor->Perm)[n - 1] != top) throw std::logic_error("GridCholesky: T is not eliminated last");
  ++factorisations;
  since_factorisation = 0;
}

// Applies sum_k s_k c_k c_k^T (s = +1 update, -1 downdate), c_k = e_a - e_b for the edges and
// sqrt(|d|) e_a for the diagonal entries, in the factor's (permuted) numbering.
void GridCholesky::Impl::updown(bool update, const std::vector<std::array<int, 2>>& edges,
                                const std::vector<std::pair<int, double>>& diag) {
  const std::size_t k = edges.size() + diag.size();
  if (k == 0) return;
  cholmod_sparse* C = cholmod_allocate_sparse(static_cast<std::size_t>(n), k, 2 * edges.size() + diag.size(), 1, 1, 0,
                                              CHOLMOD_REAL, &common);
  check("allocation");
  auto* p = static_cast<int*>(C->p);
  auto* r = static_cast<int*>(C->i);
  auto* x = static_cast<double*>(C->x);
  int nz = 0, column = 0;
  for (const auto& [a, b] : edges) {
    const int pa = position[static_cast<std::size_t>(a)], pb = position[static_cast<std::size_t>(b)];
    p[column++] = nz;
    r[nz] = std::min(pa, pb), x[nz++] = 1.0;
    r[nz] = std::max(pa, pb), x[nz++] = -1.0;
  }
  for (const auto& [a, d] : diag) {
    p[column++] = nz;
    r[nz] = position[static_cast<std::size_t>(a)], x[nz++] = std::sqrt(std::abs(d));
  }
  p[column] = nz;
  cholmod_updown(update ? 1 : 0, C, factor, &common);
  cholmod_free_sparse(&C, &common);
  check(update ? "update" : "downdate");
  modifications += static_cast<std::int64_t>(k);
  since_factorisation += static_cast<std::int64_t>(k);
}

// The change from the factored state to `flags` as rank-1 terms: all updates first, then the
// downdates, so every intermediate matrix is at least the new one, hence positive definite. A change
// costing more than about a new factorisation (n / 32 terms), or an accumulation of n / 8 since the
// last one (round-off), factorises anew.
void GridCholesky::Impl::modify(std::span<const std::uint8_t> flags) {
  // Only the edges and diagonals of nodes whose flags changed, or next to one, can change.
  std::vector<int> touched;
  for (int k = 0; k < nx * ny; ++k) {
    if (flags[static_cast<std::size_t>(k)] == state[static_cast<std::size_t>(k)]) continue;
    const int i = k % nx, j = k / nx;
    touched.push_back(k);
    if (i > 0) touched.push_back(k - 1);
    if (i + 1 < nx) touched.push_back(k + 1);
    if (j > 0) touched.push_back(k - nx);
    if (j + 1 < ny) touched.push_back(k + nx);
  }
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
  std::vector<std::array<int, 2>> added, removed;
  std::vector<std::pair<int, double>> grown, shrunk;
  auto change_diagonal = [&](int a, int d) {
    const int change = d - diagonal[static_cast<std::size_t>(a)];
    if (change != 0) (change > 0 ? grown : shrunk).emplace_back(a, change);
    diagonal[static_cast<std::size_t>(a)] = d;
  };
  for (int k : touched) {
    const int i = k % nx, j = k / nx;
    if (j == 0 || j + 1 == ny) continue;
    for (bool right : {true, false}) {
      const bool before = coupled(state, i, j, right), after = coupled(flags, i, j, right);
      if (before != after)
        (after ? added : removed).push_back({unknown(i, j), right ? unknown(i + 1, j) : unknown(i, j + 1)});
    }
    change_diagonal(unknown(i, j), diagonal_term(flags, i, j));
  }
  change_diagonal(top, top_diagonal_term(flags));
  const std::size_t terms = added.size() + removed.size() + grown.size() + shrunk.size();
  if (terms > static_cast<std::size_t>(n / 32) || static_cast<std::size_t>(since_factorisation) + terms > static_cast<std::size_t>(n / 8)) {
    factorise(flags);
    return;
  }
  updown(true, added, grown);
  updown(false, removed, shrunk);
}

void GridCholesky::set_state(std::span<const std::uint8_t> flags) {
  Impl& m = *impl_;
  if (flags.size() != static_cast<std::size_t>(m.nx) * m.ny)
    throw std::logic_error("GridCholesky::set_state: one flag per grid node expected");
  if (m.state.empty()) {
    m.factorise(flags);
  } else {
    m.modify(flags);
  }
  m.state.assign(flags.begin(), flags.end());
}

double GridCholesky::conductance() const {
  const Impl& m = *impl_;
  return static_cast<const double*>(m.factor->x)[static_cast<const int*>(m.factor->p)[m.n - 1]];
}

void GridCholesky::apply_inverse(std::span<double> x) const {
  const Impl& m = *impl_;
  const auto* p = static_cast<const int*>(m.factor->p);
  const auto* nz = static_cast<const int*>(m.factor->nz);
  const auto* rows = static_cast<const int*>(m.factor->i);
  const auto* l = static_cast<const double*>(m.factor->x);
  const int last = m.n - 1;  // T: left out, its row and column belong to the bars-free problem only
  std::vector<double> y(static_cast<std::size_t>(m.n), 0.0);
  for (int k = 0; k < last; ++k) y[static_cast<std::size_t>(k)] = x[static_cast<std::size_t>(m.order[static_cast<std::size_t>(k)])];
  for (int k = 0; k < last; ++k)  // L y = x; columns hold the diagonal (D) first
    for (int q = p[k] + 1; q < p[k] + nz[k]; ++q) y[static_cast<std::size_t>(rows[q])] -= l[q] * y[static_cast<std::size_t>(k)];
  for (int k = 0; k < last; ++k) y[static_cast<std::size_t>(k)] /= l[p[k]];
  y[static_cast<std::size_t>(last)] = 0.0;
  for (int k = last - 1; k >= 0; --k)  // L^T x = D^-1 y
    for (int q = p[k] + 1; q < p[k] + nz[k]; ++q) y[static_cast<std::size_t>(k)] -= l[q] * y[static_cast<std::size_t>(rows[q])];
  for (int k = 0; k < last; ++k) x[static_cast<std::size_t>(m.order[static_cast<std::size_t>(k)])] = y[static_cast<std::size_t>(k)];
}

std::int64_t GridCholesky::rank_one_modifications() const { return impl_->modifications; }
int GridCholesky::factorisations() const { return impl_->factorisations; }

}  // namespace crnfrac
