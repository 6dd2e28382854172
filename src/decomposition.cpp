#include "crnfrac/decomposition.hpp"

#include <fmt/format.h>
#include <metis.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <string>

#include "crnfrac/error.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {

namespace {

// Column of every atom: x wrapped into [0, Lx) and binned into `columns` equal slices.
std::vector<std::int32_t> column_of_atoms(const Network& net, int columns) {
  std::vector<std::int32_t> col(net.atom_count());
  const double lx = net.box.length.x;
  for (std::size_t i = 0; i < col.size(); ++i) {
    const double x = net.position[i].x - lx * std::floor(net.position[i].x / lx);
    col[i] = std::clamp(static_cast<std::int32_t>(x / lx * columns), 0, columns - 1);
  }
  return col;
}

// METIS on the ring of columns: vertex weight = atoms in the column, the weight of edge c -> c+1
// = 1 + bonds crossing that column boundary. With CONTIG every part is a connected arc of the
// ring, i.e. a strip; METIS places the P cuts where the fewest bonds cross within the balance.
std::vector<idx_t> partition_ring(const Network& net, const std::vector<std::int32_t>& col, int columns, int parts,
                                  double tolerance) {
  std::vector<idx_t> vwgt(columns, 0), boundary(columns, 1);  // boundary[c]: between c and c+1
  for (auto c : col) ++vwgt[c];
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const auto [i, j] = net.bonds[b];
    int c0 = col[i], c1 = col[j];
    // walk the short way round the ring from c0 to c1, crossing boundaries
    int forward = ((c1 - c0) % columns + columns) % columns;
    if (forward > columns / 2) { std::swap(c0, c1); forward = columns - forward; }
    for (int k = 0; k < forward; ++k) ++boundary[(c0 + k) % columns];
  }
  std::vector<idx_t> xadj(columns + 1), adjncy, adjwgt;
  for (int c = 0; c < columns; ++c) {
    const int left = (c + columns - 1) % columns, right = (c + 1) % columns;
    adjncy.push_back(left);
    adjwgt.push_back(boundary[left]);
    adjncy.push_back(right);
    adjwgt.push_back(boundary[c]);
    xadj[c + 1] = static_cast<idx_t>(adjncy.size());
  }
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_NUMBERING] = 0;
  options[METIS_OPTION_CONTIG] = 1;
  options[METIS_OPTION_SEED] = 20110107;  // fixed: the partition is a pure function of the sample
  options[METIS_OPTION_UFACTOR] = static_cast<idx_t>(std::max(1.0, 1000.0 * tolerance * 0.5));
  idx_t n = columns, ncon = 1, np = parts, cut = 0;
  std::vector<idx_t> part(columns, 0);
  const int status = METIS_PartGraphKway(&n, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr, adjwgt.data(),
                                         &np, nullptr, nullptr, options, &cut, part.data());
  if (status != METIS_OK) throw InputError(fmt::format("METIS failed to cut the sample into {} strips (status {})", parts, status));
  return part;
}

// Atoms per strip, edge cut and imbalance of the owners in `p`.
void count_strips(const Network& net, StripPartition& p) {
  p.atoms.assign(p.parts, 0);
  for (auto o : p.owner) ++p.atoms[o];
  p.edge_cut = 0;
  for (const Bond& b : net.bonds) p.edge_cut += p.owner[b[0]] != p.owner[b[1]];
  const double mean = static_cast<double>(net.atom_count()) / p.parts;
  p.imbalance = static_cast<double>(*std::max_element(p.atoms.begin(), p.atoms.end())) / mean - 1.0;
}

}  // namespace

StripPartition partition_strips(const Network& net, int parts, MPI_Comm comm, double tolerance) {
  StripPartition out;
  out.parts = parts;
  const std::size_t n = net.atom_count();
  out.owner.assign(n, 0);
  std::optional<std::string> error;
  if (static_cast<std::size_t>(parts) * 16 > n)
    error = fmt::format("decomposition: {} ranks for {} atoms: at most {} strips", parts, n, n / 16);
  raise_if_any(comm, error);

  out.columns = parts == 1 ? 1 : std::max(64, 200 * parts);
  if (is_root(comm) && parts > 1) {
    try {
      const auto col = column_of_atoms(net, out.columns);
      const auto ring = partition_ring(net, col, out.columns, parts, tolerance);
      // Number the arcs along x by their first column (the one whose left neighbour differs).
      std::vector<int> start(parts, -1);
      for (int c = 0; c < out.columns; ++c)
        if (ring[c] != ring[(c + out.columns - 1) % out.columns]) start[ring[c]] = c;
      if (std::count(start.begin(), start.end(), -1) > 0)
        throw InputError(fmt::format("decomposition: METIS left a strip empty for {} ranks", parts));
      std::vector<int> order(parts);
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int a, int b) { return start[a] < start[b]; });
      std::vector<int> rank_of_part(parts);
      for (int r = 0; r < parts; ++r) rank_of_part[order[r]] = r;
      for (std::size_t i = 0; i < n; ++i) out.owner[i] = rank_of_part[ring[col[i]]];
    } catch (const InputError& e) {
      error = e.what();
    }
  }
  raise_if_any(comm, error);
  MPI_Bcast(out.owner.data(), static_cast<int>(n), MPI_INT32_T, 0, comm);

  count_strips(net, out);  // identically on every rank, from the broadcast owners
  if (out.imbalance > tolerance)
    throw InputError(fmt::format("decomposition: {} strips are out of balance by {:.1f}% (> {:.1f}%): use fewer ranks",
                                 parts, 100 * out.imbalance, 100 * tolerance));
  return out;
}

StripPartition shift_strips(const Network& net, const StripPartition& current, std::span<const double> share) {
  const int parts = current.parts, columns = current.columns;
  if (parts == 1 || static_cast<int>(share.size()) != parts) return current;
  const auto col = column_of_atoms(net, columns);
  std::vector<std::int64_t> atoms(columns, 0);
  std::vector<std::int32_t> strip(columns, -1);  // of each column (-1: empty)
  for (std::size_t i = 0; i < col.size(); ++i) ++atoms[col[i]], strip[col[i]] = current.owner[i];
  // Strip 0 starts at its first column after one of another strip (on the ring of columns).
  int start = 0, previous = -1;
  for (int k = 0; k < 2 * columns; ++k) {
    const int c = k % columns;
    if (strip[c] < 0) continue;
    if (strip[c] == 0 && previous > 0) { start = c; break; }
    previous = strip[c];
  }
  // Walk the ring from there; a column goes to the strip whose share of the atoms its middle falls in.
  std::vector<std::int32_t> new_strip(columns);
  const double total = static_cast<double>(net.atom_count());
  double before = 0.0, end = total * share[0];
  int r = 0;
  for (int k = 0; k < columns; ++k) {
    const int c = (start + k) % columns;
    while (r < parts - 1 && before + 0.5 * static_cast<double>(atoms[c]) > end) end += total * share[++r];
    new_strip[c] = r;
    before += static_cast<double>(atoms[c]);
  }
  StripPartition out = current;
  for (std::size_t i = 0; i < col.size(); ++i) out.owner[i] = new_strip[col[i]];
  count_strips(net, out);
  return out;
}

}  // namespace crnfrac
