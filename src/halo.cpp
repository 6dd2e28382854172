#include "crnfrac/halo.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

#include "crnfrac/error.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {

namespace {

// The terms a rank needs: every angle with an owned atom, every bond with an owned end or in
// such an angle. Their atoms are the owned atoms plus ghosts at most two bonds away.
struct NeededTerms {
  std::vector<std::int32_t> bonds;
  std::vector<std::int32_t> ghosts;  // ascending global index
};

NeededTerms needed_terms(const Network& net, const std::vector<Angle>& angles, const std::vector<std::int32_t>& owner,
                         int rank) {
  NeededTerms out;
  std::vector<std::uint8_t> bond_needed(net.bond_count(), 0), atom_needed(net.atom_count(), 0);
  for (const Angle& g : angles) {
    if (owner[g.vertex] == rank || owner[g.end1] == rank || owner[g.end2] == rank)
      bond_needed[g.bond1] = bond_needed[g.bond2] = 1;
  }
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const auto [i, j] = net.bonds[b];
    if (owner[i] == rank || owner[j] == rank) bond_needed[b] = 1;
    if (!bond_needed[b]) continue;
    out.bonds.push_back(static_cast<std::int32_t>(b));
    atom_needed[i] = atom_needed[j] = 1;
  }
  for (std::size_t i = 0; i < net.atom_count(); ++i)
    if (atom_needed[i] && owner[i] != rank) out.ghosts.push_back(static_cast<std::int32_t>(i));
  return out;
}

// Where a rank's strip begins along x: after the widest gap between its atoms' x, cyclically in
// a periodic box (a strip may cross the seam at x = 0), else at its smallest x.
double strip_start_x(const Network& net, const std::vector<std::int32_t>& atoms) {
  std::vector<double> x;
  for (const auto i : atoms) x.push_back(net.position[i].x);
  if (x.empty()) return 0.0;
  std::sort(x.begin(), x.end());
  if (!net.box.periodic[0]) return x.front();
  double start = x.front(), widest = x.front() + net.box.length.x - x.back();
  for (std::size_t k = 1; k < x.size(); ++k)
    if (x[k] - x[k - 1] > widest) widest = x[k] - x[k - 1], start = x[k];
  return start;
}

// The group of every atom in the memory order of the local atoms, which go group by group and
// along x in each from their strip's left end (a strip across the periodic seam runs from its
// left end on, not from x = 0). Lattice-ordered networks (most bonds join atoms at one of a few
// index differences, as in a honeycomb strip) keep their levels, the runs of indices along which
// x grows: the neighbour offsets are then constant along a level and load contiguously. In a CRN
// the bond switches scatter the neighbours in index (the four commonest differences cover a third
// of the bonds), so the groups are bands three bond lengths high, which keeps a chunk's
// neighbours in the L1 cache (1.17x on the 44k CRN; the honeycomb runs 1.15x slower in bands:
// docs/dev/2026-12-optimisation-rounds.md, round 5).
std::vector<double> memory_groups(const Network& net) {
  const std::size_t n = net.atom_count();
  std::map<std::int64_t, std::int64_t> difference_count;
  for (const auto& [i, j] : net.bonds) ++difference_count[std::abs(static_cast<std::int64_t>(i) - j)];
  std::vector<std::int64_t> counts;
  for (const auto& [d, c] : difference_count) counts.push_back(c);
  std::sort(counts.rbegin(), counts.rend());
  const std::int64_t common = std::accumulate(counts.begin(), counts.begin() + std::min<std::size_t>(4, counts.size()),
                                              std::int64_t{0});
  std::vector<double> group(n, 0.0);
  if (net.bond_count() > 0 && common < 0.9 * static_cast<double>(net.bond_count())) {
    const double band = 3.0 * mean_bond_length(net);
    double y0 = INFINITY;
    for (const Vec2& p : net.position) y0 = std::min(y0, p.y);
    for (std::size_t i = 0; i < n; ++i) group[i] = std::floor((net.position[i].y - y0) / band);
  } else {
    for (std::size_t i = 1; i < n; ++i)  // a new level where x falls back by more than half the box
      group[i] = group[i - 1] + (net.position[i].x < net.position[i - 1].x - 0.5 * net.box.length.x ? 1.0 : 0.0);
  }
  return group;
}

}  // namespace

LocalDomain build_strip_domain(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
                               int strip) {
  LocalDomain d;
  d.rank = strip;
  d.ranks = partition.parts;
  const auto& owner = partition.owner;
  const NeededTerms mine = needed_terms(net, angles, owner, d.rank);
  for (std::size_t i = 0; i < net.atom_count(); ++i)
    if (owner[i] == d.rank) d.global_atom.push_back(static_cast<std::int32_t>(i));
  d.owned = static_cast<std::int32_t>(d.global_atom.size());
  d.global_atom.insert(d.global_atom.end(), mine.ghosts.begin(), mine.ghosts.end());
  // Memory order (memory_groups), with the atoms bonded across the strip's edges apart: owned
  // atoms bonded to a ghost go last, so the force kernel evaluates the others while the halo
  // exchange is in flight; ghosts bonded to an owned atom go first, because only their angles act
  // on owned atoms and the kernel's vertex pass stops after them.
  const auto group = memory_groups(net);
  const double x0 = strip_start_x(net, std::vector(d.global_atom.begin(), d.global_atom.begin() + d.owned));
  std::vector<std::uint8_t> crosses(net.atom_count(), 0);
  for (const auto& [i, j] : net.bonds)
    if ((owner[i] == d.rank) != (owner[j] == d.rank)) crosses[i] = crosses[j] = 1;
  // Sort keys computed once per held atom (the sorts compare each atom many times): the atoms
  // bonded across an edge last among the owned ones, first among the ghosts.
  using Key = std::tuple<bool, double, double, double, std::int32_t>;
  std::vector<Key> key(net.atom_count());
  for (std::size_t k = 0; k < d.global_atom.size(); ++k) {
    const std::int32_t i = d.global_atom[k];
    const double x = net.position[i].x - x0;
    const bool edge_last = static_cast<std::int32_t>(k) < d.owned ? crosses[i] != 0 : crosses[i] == 0;
    key[i] = Key(edge_last, group[i], net.box.periodic[0] ? wrap(x, net.box.length.x) : x, net.position[i].y, i);
  }
  auto by_key = [&](std::int32_t i, std::int32_t j) { return key[i] < key[j]; };
  std::sort(d.global_atom.begin(), d.global_atom.begin() + d.owned, by_key);
  std::sort(d.global_atom.begin() + d.owned, d.global_atom.end(), by_key);
  d.near_ghosts = static_cast<std::int32_t>(std::count_if(d.global_atom.begin() + d.owned, d.global_atom.end(),
                                                           [&](std::int32_t g) { return crosses[g] != 0; }));
  d.global_bond = mine.bonds;

  std::set<int> ghost_owners;
  for (auto g : mine.ghosts) ghost_owners.insert(owner[g]);
  std::set<int> allowed;
  if (d.ranks > 1) {
    allowed.insert((d.rank + 1) % d.ranks);
    allowed.insert((d.rank + d.ranks - 1) % d.ranks);
  }
  for (int q : ghost_owners)
    if (!allowed.count(q))
      throw InputError(fmt::format("decomposition: with {} ranks strip {} needs ghost atoms from strip {}, which is "
                                   "not its neighbour: the strips are narrower than the two-bond ghost depth; use fewer ranks",
                                   d.ranks, d.rank, q));

  // Local index of every global atom held here (-1 elsewhere), to express the lists locally.
  std::vector<std::int32_t> local(net.atom_count(), -1);
  for (std::size_t k = 0; k < d.global_atom.size(); ++k) local[d.global_atom[k]] = static_cast<std::int32_t>(k);
  // The ghost relation is symmetric (two bonds either way), so my ghost owners are exactly the
  // ranks holding my atoms as ghosts; what they need follows from their own needed terms.
  for (int q : ghost_owners) {
    LocalDomain::Neighbour nb;
    nb.rank = q;
    for (auto g : mine.ghosts)
      if (owner[g] == q) nb.recv.push_back(local[g]);
    for (auto g : needed_terms(net, angles, owner, q).ghosts)
      if (owner[g] == d.rank) nb.send.push_back(local[g]);
    d.neighbours.push_back(std::move(nb));
  }
  return d;
}

LocalDomain build_local_domain(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
                               MPI_Comm comm) {
  if (partition.parts != mpi_size(comm))
    throw std::invalid_argument("build_local_domain: the partition has another number of strips than the communicator ranks");
  LocalDomain d;
  std::optional<std::string> error;
  try {
    d = build_strip_domain(net, angles, partition, mpi_rank(comm));
  } catch (const InputError& e) {
    error = e.what();
  }
  raise_if_any(comm, error);
  return d;
}

HaloExchange::HaloExchange(const LocalDomain& domain, MPI_Comm comm) : domain_(domain), comm_(comm) {
  send_buffer_.resize(domain.neighbours.size());
  recv_buffer_.resize(domain.neighbours.size());
  requests_.resize(2 * domain.neighbours.size());
}

HaloExchange::~HaloExchange() { finish(); }

void HaloExchange::start(std::span<double* const> fields) {
  finish();
  fields_.assign(fields.begin(), fields.end());
  const std::size_t nf = fields.size();
  constexpr int kTag = 41;
  for (std::size_t k = 0; k < domain_.neighbours.size(); ++k) {
    const auto& nb = domain_.neighbours[k];
    recv_buffer_[k].resize(nb.recv.size() * nf);
    MPI_Irecv(recv_buffer_[k].data(), static_cast<int>(recv_buffer_[k].size()), MPI_DOUBLE, nb.rank, kTag, comm_,
              &requests_[2 * k]);
  }
  for (std::size_t k = 0; k < domain_.neighbours.size(); ++k) {
    const auto& nb = domain_.neighbours[k];
    auto& buf = send_buffer_[k];
    buf.resize(nb.send.size() * nf);
    for (std::size_t f = 0; f < nf; ++f) {
      const double* src = fields[f];
      double* dst = buf.data() + f * nb.send.size();
      for (std::size_t s = 0; s < nb.send.size(); ++s) dst[s] = src[nb.send[s]];
    }
    MPI_Isend(buf.data(), static_cast<int>(buf.size()), MPI_DOUBLE, nb.rank, kTag, comm_, &requests_[2 * k + 1]);
  }
}

void HaloExchange::finish() {
  if (fields_.empty()) return;
  MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
  for (std::size_t k = 0; k < domain_.neighbours.size(); ++k) {
    const auto& nb = domain_.neighbours[k];
    for (std::size_t f = 0; f < fields_.size(); ++f) {
      const double* src = recv_buffer_[k].data() + f * nb.recv.size();
      double* dst = fields_[f];
      for (std::size_t s = 0; s < nb.recv.size(); ++s) dst[nb.recv[s]] = src[s];
    }
  }
  fields_.clear();
}

}  // namespace crnfrac
