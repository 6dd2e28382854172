#include "crnfrac/md_kernel.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <tuple>

namespace crnfrac {
namespace {

// Index of the slot pair (k, l), k < l, among the pairs (0,1), (0,2), ..., (1,2), ... of `slots`.
constexpr std::size_t pair_index(std::size_t k, std::size_t l, std::size_t slots) {
  return k * slots - k * (k + 1) / 2 + (l - k - 1);
}

// The hot loops run over chunks of kChunk atoms: their per-chunk buffers (27 KB for 3 slots) stay
// in the L1 cache. Shorter chunks cost more in loop overhead (measured on the 44k honeycomb: 64
// and 32 a little slower, 16 half as fast).
constexpr std::size_t kChunk = 128;

// 1/sqrt(r2) to a few ulp without a double square root and divide, which bound the bond loop's
// throughput: the single-precision ones (cheap, and twice as wide) seed two Newton steps in
// double (relative error 1e-7 -> 1e-14 -> rounding). For r2 beyond the float range the seed is 0
// and stays 0: such a bond is broken and its force multiplied by zero.
inline double inverse_sqrt(double r2) {
  double y = static_cast<double>(1.0f / std::sqrt(static_cast<float>(r2)));
  y *= 1.5 - 0.5 * r2 * y * y;
  y *= 1.5 - 0.5 * r2 * y * y;
  return y;
}

// The width of the bond loop's vectors (GCC takes 16 entries at a time: int32 flags beside doubles).
constexpr std::size_t kBlock = 16;

// The pieces of every chunk of `length` entries, by whole vectors of kBlock entries from the
// chunk's start (the bond loop's width). A vector loads contiguously where rows [row0, row0 + rows)
// of `index` (rows of `length` entries) have one constant offset each over it, and consecutive
// such vectors with the same offsets form one piece. A piece that began or ended inside a vector
// loaded and stored across cache lines and ended in scalar entries (a honeycomb whose runs were
// cut at entry 71 of each chunk ran 1.2x slower, at entry 64 1.01x), so a vector where a run ends
// instead blends the vectors of its runs (one row, up to kMaxRuns runs) or gathers. `bound` is
// the length of the array the index points into (a run's vector must load within it). `blocks`,
// if given, replaces the chunks: chunk c spans entries [blocks[c], blocks[c + 1]).
OffsetPieces constant_offset_pieces(const std::vector<std::int32_t>& index, std::size_t length, std::size_t row0,
                                    std::size_t rows, std::size_t bound, const std::vector<std::size_t>* blocks = nullptr) {
  using Piece = OffsetPieces::Piece;
  OffsetPieces out;
  auto offset = [&](std::size_t r, std::size_t i) {
    return static_cast<std::int32_t>(index[(row0 + r) * length + i] - static_cast<std::int64_t>(i));
  };
  // The runs of row 0 over the vector's entries [first + begin, first + end) into `piece`; false if
  // there are more than kMaxRuns or a run's vector would load beyond the rows. A blended vector's
  // unused runs repeat its last one, so their loads stay in range.
  auto blend = [&](std::size_t first, Piece& piece) {
    int runs = 0;
    for (std::int32_t j = piece.begin; j < piece.end; ++j) {
      const std::int32_t o = offset(0, first + j);
      if (runs > 0 && o == piece.offset[runs - 1]) continue;
      const std::int64_t lowest = static_cast<std::int64_t>(first) + piece.begin + o;
      if (runs == OffsetPieces::kMaxRuns || lowest < 0 || lowest + (piece.end - piece.begin) > static_cast<std::int64_t>(bound))
        return false;
      if (runs > 0) piece.run_end[runs - 1] = j;
      piece.offset[runs++] = o;
    }
    piece.runs = runs;
    if (runs == 1) return true;
    for (int r = runs; r < OffsetPieces::kMaxRuns; ++r) piece.offset[r] = piece.offset[r - 1];
    for (int r = runs - 1; r < OffsetPieces::kMaxRuns - 1; ++r) piece.run_end[r] = piece.end;
    return true;
  };
  auto uniform = [&](std::size_t first, Piece& piece) {
    for (std::size_t r = 0; r < rows; ++r) {
      piece.offset[r] = offset(r, first + piece.begin);
      for (std::int32_t j = piece.begin + 1; j < piece.end; ++j)
        if (offset(r, first + j) != piece.offset[r]) return false;
    }
    return true;
  };
  const std::size_t chunks = blocks ? blocks->size() - 1 : (length + kChunk - 1) / kChunk;
  for (std::size_t c = 0; c < chunks; ++c) {
    const std::size_t first = blocks ? (*blocks)[c] : c * kChunk;
    const std::size_t size = (blocks ? (*blocks)[c + 1] : std::min(length, first + kChunk)) - first;
    out.chunk_start.push_back(static_cast<std::int32_t>(out.pieces.size()));
    for (std::size_t begin = 0; begin < size; begin += kBlock) {
      Piece piece{static_cast<std::int32_t>(begin), static_cast<std::int32_t>(std::min(size, begin + kBlock)), {}, 1, {}};
      std::fill(std::begin(piece.offset), std::end(piece.offset), OffsetPieces::kGathered);
      const bool loads = rows == 1 ? blend(first, piece) : uniform(first, piece);
      if (!loads) {
        piece.runs = 1;
        std::fill(std::begin(piece.offset), std::end(piece.offset), OffsetPieces::kGathered);
      }
      Piece* last = out.pieces.size() > static_cast<std::size_t>(out.chunk_start.back()) ? &out.pieces.back() : nullptr;
      if (piece.runs == 1 && last && last->runs == 1 && std::equal(piece.offset, piece.offset + 4, last->offset))
        last->end = piece.end;
      else
        out.pieces.push_back(piece);
    }
  }
  out.chunk_start.push_back(static_cast<std::int32_t>(out.pieces.size()));
  return out;
}

// The adjacency of `net` with each atom's bonds sorted by the direction of the bond vector in the
// reference positions. The slot order fixes the summation order of every atom's force, so it
// must depend on the global network only; by direction, the atoms of a lattice level all have
// their neighbours in the same order, also across the periodic seam, so the neighbour offsets
// stay constant along the level (by bond index, the seam atoms had two slots swapped).
Adjacency bonds_by_direction(const Network& net) {
  Adjacency adj = build_adjacency(net);
  std::vector<std::tuple<double, std::int32_t, std::int32_t>> entries;
  for (std::size_t g = 0; g < net.atom_count(); ++g) {
    entries.clear();
    for (std::int32_t e = adj.offset[g]; e < adj.offset[g + 1]; ++e) {
      const std::int32_t b = adj.bond[e];
      const Vec2 d = net.bonds[b][0] == static_cast<std::int32_t>(g) ? net.bond_vector(b) : -net.bond_vector(b);
      entries.emplace_back(std::atan2(d.y, d.x), b, adj.neighbour[e]);
    }
    std::sort(entries.begin(), entries.end());
    for (std::size_t k = 0; k < entries.size(); ++k) {
      adj.bond[adj.offset[g] + k] = std::get<1>(entries[k]);
      adj.neighbour[adj.offset[g] + k] = std::get<2>(entries[k]);
    }
  }
  return adj;
}

}  // namespace

AtomState local_state(const Network& net, const LocalDomain& domain, std::span<const Vec2> velocity) {
  AtomState s;
  s.resize(domain.global_atom.size());
  for (std::size_t k = 0; k < domain.global_atom.size(); ++k) {
    const auto g = domain.global_atom[k];
    s.x[k] = net.position[g].x;
    s.y[k] = net.position[g].y;
    s.vx[k] = velocity.empty() ? 0.0 : velocity[g].x;
    s.vy[k] = velocity.empty() ? 0.0 : velocity[g].y;
  }
  return s;
}

BondKernel::BondKernel(const Network& reference, const std::vector<Angle>& angles, const LocalDomain& domain,
                       const KernelParams& params, std::span<const std::uint8_t> broken)
    : domain_(domain), p_(params), box_(reference.box), local_(domain.global_atom.size()) {
  const auto& net = reference;
  if (!(box_.length.x > 0.0)) throw std::invalid_argument("BondKernel: the padding slots need a box with Lx > 0");
  std::vector<std::int32_t> local_atom(net.atom_count(), -1), local_bond(net.bond_count(), -1);
  for (std::size_t k = 0; k < local_; ++k) local_atom[domain.global_atom[k]] = static_cast<std::int32_t>(k);
  const std::int32_t owned = domain.owned;

  const std::size_t nb = domain.global_bond.size();
  broken_.resize(nb);
  bond_counted_.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const auto g = domain.global_bond[b];
    local_bond[g] = static_cast<std::int32_t>(b);
    broken_[b] = !broken.empty() && broken[g] != 0;
    bond_counted_[b] = local_atom[net.bonds[g][0]] < owned;
  }

  // Slots: the bonds of each atom by direction, padded to the global maximum degree (every rank
  // pads every atom alike, so even the sign of a zero force is rank-independent).
  const Adjacency adj = bonds_by_direction(net);
  int max_degree = 0;
  for (std::size_t g = 0; g < net.atom_count(); ++g) max_degree = std::max(max_degree, adj.degree(static_cast<std::int32_t>(g)));
  if (max_degree > 4) throw std::invalid_argument("BondKernel: atoms with more than 4 bonds are not supported");
  slots_ = max_degree <= 3 ? 3 : 4;
  const std::size_t nl = local_, slots = static_cast<std::size_t>(slots_);
  const std::size_t pairs = slots * (slots - 1) / 2;
  neighbour_.resize(slots * nl);
  for (std::size_t k = 0; k < slots; ++k)
    for (std::size_t v = 0; v < nl; ++v) neighbour_[k * nl + v] = static_cast<std::int32_t>(v);
  image_x_.assign(slots * nl, 1);
  image_y_.assign(slots * nl, 0);
  live_.assign(slots * nl, 0);
  slot_bond_.assign(slots * nl, -1);
  for (std::size_t v = 0; v < nl; ++v) {
    const std::int32_t g = domain.global_atom[v];
    for (std::int32_t k = 0; k < adj.degree(g); ++k) {
      const std::int32_t bond = adj.bond[adj.offset[g] + k], b = local_bond[bond];
      if (b < 0) continue;  // a ghost's bond beyond the halo: no owned atom needs its angles
      // The image shift of the bond from its first to its second atom, negated at the second
      // atom: the two ends then see exactly negated separations.
      const auto [i, j] = net.bonds[bond];
      const Vec2 d = net.position[j] - net.position[i];
      const Vec2 shift = net.box.minimum_image(d) - d;  // (nx Lx + ny tilt, ny Ly)
      const long ny = net.box.periodic[1] ? std::lround(shift.y / net.box.length.y) : 0;
      const long nx = std::lround((shift.x - static_cast<double>(ny) * net.box.tilt) / net.box.length.x);
      const int sign = i == g ? 1 : -1;
      const std::size_t e = static_cast<std::size_t>(k) * nl + v;
      neighbour_[e] = local_atom[i == g ? j : i];
      image_x_[e] = sign * static_cast<SlotFlag>(nx);
      image_y_[e] = sign * static_cast<SlotFlag>(ny);
      slot_bond_[e] = b;
      live_[e] = !broken_[b];
    }
  }
  auto slot_of = [&](std::int32_t atom, std::int32_t bond) {
    for (std::int32_t k = 0; k < adj.degree(atom); ++k)
      if (adj.bond[adj.offset[atom] + k] == bond) return static_cast<std::size_t>(k);
    throw std::invalid_argument("BondKernel: an angle's bond does not meet its vertex");
  };
  present_.assign(pairs * nl, 0);
  for (const Angle& g : angles) {
    const std::int32_t v = local_atom[g.vertex];
    if (v < 0) continue;
    const std::size_t k = slot_of(g.vertex, g.bond1), l = slot_of(g.vertex, g.bond2);
    present_[pair_index(std::min(k, l), std::max(k, l), slots) * nl + v] = 1;
  }
  push_x_.assign(slots * nl + 1, 0.0);
  push_y_.assign(slots * nl + 1, 0.0);
  work_.assign(nl, 0.0);

  // Owned atom i takes from the neighbour n across its bond slot k the push of n's angles at
  // n's slot of that bond. Those angles all have i as an end, so the domain holds their bonds.
  gather_entry_.assign(slots * owned, static_cast<std::int32_t>(slots * nl));
  for (std::int32_t i = 0; i < owned; ++i) {
    const std::int32_t g = domain.global_atom[i];
    for (std::int32_t k = 0; k < adj.degree(g); ++k) {
      const std::int32_t bond = adj.bond[adj.offset[g] + k], n = local_atom[adj.neighbour[adj.offset[g] + k]];
      const std::size_t s = slot_of(adj.neighbour[adj.offset[g] + k], bond);
      for (std::size_t o = 0; o < slots; ++o)
        if (o != s && present_[pair_index(std::min(o, s), std::max(o, s), slots) * nl + n] && slot_bond_[o * nl + n] < 0)
          throw std::logic_error("BondKernel: the domain lacks a bond of an angle at an owned atom");
      gather_entry_[k * owned + i] = static_cast<std::int32_t>(s * nl + n);
    }
  }
  // The leading whole chunks of atoms whose slots all hold owned atoms: their vertex pass reads
  // no ghost (padding slots point at the atom itself).
  std::size_t ghost_free = 0;
  while (ghost_free < static_cast<std::size_t>(owned)) {
    bool reads_ghost = false;
    for (std::size_t k = 0; k < slots; ++k) reads_ghost |= neighbour_[k * nl + ghost_free] >= owned;
    if (reads_ghost) break;
    ++ghost_free;
  }
  ghost_free_end_ = ghost_free / kChunk * kChunk;
  for (std::size_t k = 0; k < slots; ++k) neighbour_pieces_.push_back(constant_offset_pieces(neighbour_, nl, k, 1, nl));
  gather_pieces_ = constant_offset_pieces(gather_entry_, static_cast<std::size_t>(owned), 0, slots, slots * nl + 1);
  if (p_.layout == KernelLayout::bond_once) build_bond_list();
}

void BondKernel::build_bond_list() {
  const std::size_t nl = local_, slots = static_cast<std::size_t>(slots_);
  // The atoms whose slots the vertex pass reads: those in the pass and the rest of its last chunk
  // (far ghosts, whose results nothing uses; their slots must still hold their live bonds).
  const auto in_pass = std::min(nl, (static_cast<std::size_t>(domain_.owned + domain_.near_ghosts) + kChunk - 1) / kChunk * kChunk);
  BondList& list = list_;
  list.read.assign(slots * nl, 0);
  list.flip.assign(slots * nl, 0);
  std::vector<std::int32_t> first, second;
  auto add = [&](std::int32_t a, std::int32_t b, std::size_t e) {
    first.push_back(a);
    second.push_back(b);
    list.image_x.push_back(e == SIZE_MAX ? 1 : image_x_[e]);
    list.image_y.push_back(e == SIZE_MAX ? 0 : image_y_[e]);
    list.bond.push_back(e == SIZE_MAX ? -1 : slot_bond_[e]);
    list.live.push_back(e == SIZE_MAX ? 0 : live_[e]);
  };
  auto stored_here = [&](std::size_t v, std::size_t e) {
    const auto n = static_cast<std::size_t>(neighbour_[e]);
    return n >= in_pass || v < n;
  };
  const auto padding = static_cast<std::int32_t>(first.size());
  add(0, 0, SIZE_MAX);
  // Block c: the elements stored at the atoms of chunk c, by slot row, then atom. The vertex pass
  // evaluates it just before chunk c, whose other elements are at lower atoms: all in cache.
  for (std::size_t chunk_first = 0; chunk_first < in_pass; chunk_first += kChunk) {
    list.block.push_back(chunk_first == 0 ? 0 : first.size());
    for (std::size_t k = 0; k < slots; ++k)
      for (std::size_t v = chunk_first; v < std::min(in_pass, chunk_first + kChunk); ++v) {
        const std::size_t e = k * nl + v;
        if (slot_bond_[e] < 0 || !stored_here(v, e)) continue;
        list.read[e] = static_cast<std::int32_t>(first.size());
        add(static_cast<std::int32_t>(v), neighbour_[e], e);
      }
  }
  list.block.push_back(first.size());
  // The other end of each bond reads the element of its lower end: the slot there of the same bond.
  for (std::size_t k = 0; k < slots; ++k)
    for (std::size_t v = 0; v < in_pass; ++v) {
      const std::size_t e = k * nl + v;
      if (slot_bond_[e] < 0) {
        list.read[e] = padding;
        continue;
      }
      if (stored_here(v, e)) continue;
      const auto n = static_cast<std::size_t>(neighbour_[e]);
      for (std::size_t l = 0; l < slots; ++l)
        if (slot_bond_[l * nl + n] == slot_bond_[e]) list.read[e] = list.read[l * nl + n];
      list.flip[e] = 1;
    }
  const std::size_t size = first.size();
  list.atoms = std::move(first);
  list.atoms.insert(list.atoms.end(), second.begin(), second.end());
  list.pieces = constant_offset_pieces(list.atoms, size, 0, 2, nl, &list.block);
  for (std::size_t k = 0; k < slots; ++k) list.read_pieces.push_back(constant_offset_pieces(list.read, nl, k, 1, size));
  for (auto* row : {&list.ex, &list.ey, &list.iu, &list.lu, &list.bf, &list.pw}) row->assign(size, 0.0);
  if (p_.damp_angles)
    for (auto* row : {&list.wx, &list.wy}) row->assign(size, 0.0);
}

namespace {

struct Coefficients {
  double lx, ly, tilt;           // box (periodic image shifts)
  double k_r, a0, eta_k, eps2;   // bonds: spring, dashpot eta k_r, break threshold eps^2
  double k_t, c0, eta;           // angles
};

// Where a piece's index row is v + offset for every atom v of the piece, the bond loop loads its
// neighbours' values contiguously; in a blended vector it loads the contiguous vector of each run
// and selects per entry; elsewhere it gathers through the index array. All give the same values,
// and the arithmetic is the same code, so a piece boundary (which differs between ranks) changes
// nothing.
struct Gathered {
  const std::int32_t* __restrict index;  // of the piece's first atom
  double operator()(const double* __restrict a, std::size_t j) const { return a[index[j]]; }
};
struct Offset {
  std::int64_t first;  // neighbour index of the piece's first atom
  double operator()(const double* __restrict a, std::size_t j) const { return a[first + static_cast<std::int64_t>(j)]; }
};
// (Members, not arrays: GCC vectorises the loads only then.)
struct Blended {
  std::int64_t first0, first1, first2;  // each run's neighbour index at the piece's first atom
  std::int64_t end0, end1;              // the first two runs' ends, from the piece's first atom
  double operator()(const double* __restrict a, std::size_t j) const {
    static_assert(OffsetPieces::kMaxRuns == 3);
    const std::int64_t i = static_cast<std::int64_t>(j);
    const double p = a[first0 + i], q = a[first1 + i], r = a[first2 + i];
    const double pq = i < end0 ? p : q;
    return i < end1 ? pq : r;
  }
};

// Per chunk of atoms, what the bond loop of each slot leaves for the angle loop.
template <int S>
struct alignas(64) ChunkBonds {
  double ex[S][kChunk], ey[S][kChunk];  // unit bond vector
  double iu[S][kChunk];                 // 1 / |u|
  double lu[S][kChunk];                 // 1 while the bond is intact
  double bf[S][kChunk];                 // spring + dashpot force along e on v
  double pw[S][kChunk];                 // dashpot power
  double wx[S][kChunk], wy[S][kChunk];  // relative velocity (angle damping only)
  double sx[kChunk], sy[kChunk];        // self force
};

// The bonds of one slot of m atoms (their own values through `self`, their slot entries from e0),
// into the chunk rows from ex etc.: break check, spring + dashpot force along the unit bond
// vector, dashpot power, 1/r and liveness (and relative velocities) for the angle loop. Each
// quantity goes to the chunk once: the loop is bound by its loads and stores, not by its
// arithmetic. Returns the slots that died. The bond-once pass runs the same code over its list.
template <bool Damped, bool PeriodicY, typename Self, typename Neighbour>
std::int64_t slot_bonds(std::size_t m, Self self, std::size_t e0, Neighbour neighbour,
                        const double* __restrict x, const double* __restrict y, const double* __restrict vx,
                        const double* __restrict vy, const std::int32_t* __restrict image_x,
                        const std::int32_t* __restrict image_y, std::int32_t* __restrict live, const Coefficients& c,
                        double* __restrict ex, double* __restrict ey, double* __restrict iu, double* __restrict lu,
                        double* __restrict bf, double* __restrict pw, double* __restrict wx, double* __restrict wy) {
  std::int64_t died = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t e = e0 + j;
    // A strip (y not periodic) has no image shifts along y: a load and a conversion less per bond
    // (1.06x on the CRN, whose bond loop is bound by its loads).
    const double dx = PeriodicY ? neighbour(x, j) - self(x, j) + (image_x[e] * c.lx + image_y[e] * c.tilt)
                                : neighbour(x, j) - self(x, j) + image_x[e] * c.lx;
    const double dy = PeriodicY ? neighbour(y, j) - self(y, j) + image_y[e] * c.ly : neighbour(y, j) - self(y, j);
    const double r2 = dx * dx + dy * dy;
    const double was = live[e];
    const double now = r2 > c.eps2 ? 0.0 : was;
    live[e] = now != 0.0;
    died += was != now;
    const double inv_r = inverse_sqrt(r2);
    const double r = r2 * inv_r;
    const double ux = dx * inv_r, uy = dy * inv_r;
    const double dvx = neighbour(vx, j) - self(vx, j), dvy = neighbour(vy, j) - self(vy, j);
    const double rdot = ux * dvx + uy * dvy;
    ex[j] = ux;
    ey[j] = uy;
    iu[j] = inv_r;
    lu[j] = now;
    bf[j] = (c.k_r * (r - c.a0) + c.eta_k * rdot) * now;
    pw[j] = now * c.eta_k * rdot * rdot;
    if constexpr (Damped) { wx[j] = dvx; wy[j] = dvy; }
  }
  return died;
}

// Calls bonds(k, j0, e, m, source) for every piece of slot row k of the chunk of atoms from
// `first` (entries j0 .. j0 + m of the chunk, slot entries from e), for every slot k, with
// `source` the piece's accessor through `index` (into neighbours' values or list elements);
// returns the sum of what the calls return (the slots that died).
template <int S, typename Bonds>
[[gnu::always_inline]] inline std::int64_t for_each_slot_piece(std::size_t chunk, std::size_t first, std::size_t nl,
                                                               const OffsetPieces* __restrict pieces,
                                                               const std::int32_t* __restrict index, Bonds bonds) {
  std::int64_t died = 0;
#pragma GCC unroll 4
  for (int k = 0; k < S; ++k) {
    const std::size_t e0 = k * nl + first;
    const OffsetPieces& row = pieces[k];
    for (std::int32_t p = row.chunk_start[chunk]; p < row.chunk_start[chunk + 1]; ++p) {
      const OffsetPieces::Piece& piece = row.pieces[p];
      const std::size_t j0 = piece.begin, m = piece.end - j0;
      const std::int64_t at = static_cast<std::int64_t>(first + j0);
      if (piece.offset[0] == OffsetPieces::kGathered)
        died += bonds(k, j0, e0 + j0, m, Gathered{index + e0 + j0});
      else if (piece.runs == 1)
        died += bonds(k, j0, e0 + j0, m, Offset{at + piece.offset[0]});
      else
        died += bonds(k, j0, e0 + j0, m,
                      Blended{at + piece.offset[0], at + piece.offset[1], at + piece.offset[2],
                              piece.run_end[0] - piece.begin, piece.run_end[1] - piece.begin});
    }
  }
  return died;
}

// The bond loops of the vertex pass for the per-atom layout: the bonds of every slot of the chunk
// of atoms from `first`. Returns the slots that died.
template <int S, bool Damped, bool PeriodicY>
std::int64_t chunk_slot_bonds(ChunkBonds<S>& ch, std::size_t chunk, std::size_t first, std::size_t nl,
                              const double* __restrict x, const double* __restrict y, const double* __restrict vx,
                              const double* __restrict vy, const std::int32_t* __restrict nbr,
                              const OffsetPieces* __restrict pieces, const std::int32_t* __restrict image_x,
                              const std::int32_t* __restrict image_y, std::int32_t* __restrict live, const Coefficients c) {
  return for_each_slot_piece<S>(chunk, first, nl, pieces, nbr, [&](int k, std::size_t j0, std::size_t e, std::size_t m, auto neighbour) {
    return slot_bonds<Damped, PeriodicY>(m, Offset{static_cast<std::int64_t>(first + j0)}, e, neighbour, x, y, vx, vy,
                                         image_x, image_y, live, c, ch.ex[k] + j0, ch.ey[k] + j0, ch.iu[k] + j0,
                                         ch.lu[k] + j0, ch.bf[k] + j0, ch.pw[k] + j0, ch.wx[k] + j0, ch.wy[k] + j0);
  });
}

// What the bond-once pass computed, per element of its list.
struct BondRows {
  const double *__restrict ex, *__restrict ey, *__restrict iu, *__restrict lu, *__restrict bf, *__restrict pw,
      *__restrict wx, *__restrict wy;
};

// The bond loop of the bond-once pass over block `chunk` of the list (from element `first`): the
// same slot_bonds, from each element's first atom to its second.
template <bool Damped, bool PeriodicY>
void list_bonds(std::size_t chunk, std::size_t first, const std::int32_t* __restrict atoms, std::size_t size,
                const OffsetPieces& pieces, const double* __restrict x, const double* __restrict y,
                const double* __restrict vx, const double* __restrict vy, const std::int32_t* __restrict image_x,
                const std::int32_t* __restrict image_y, std::int32_t* __restrict live, const Coefficients c,
                double* __restrict ex, double* __restrict ey, double* __restrict iu, double* __restrict lu,
                double* __restrict bf, double* __restrict pw, double* __restrict wx, double* __restrict wy) {
  for (std::int32_t p = pieces.chunk_start[chunk]; p < pieces.chunk_start[chunk + 1]; ++p) {
    const OffsetPieces::Piece& piece = pieces.pieces[p];
    const std::size_t i = first + piece.begin;
    auto bonds = [&](auto self, auto neighbour) {
      slot_bonds<Damped, PeriodicY>(piece.end - piece.begin, self, i, neighbour, x, y, vx, vy, image_x, image_y, live, c,
                                    ex + i, ey + i, iu + i, lu + i, bf + i, pw + i, wx + (Damped ? i : 0),
                                  wy + (Damped ? i : 0));  // (wx, wy: empty unless damped)
    };
    const auto at = static_cast<std::int64_t>(i);
    if (piece.offset[0] == OffsetPieces::kGathered)
      bonds(Gathered{atoms + i}, Gathered{atoms + size + i});
    else
      bonds(Offset{at + piece.offset[0]}, Offset{at + piece.offset[1]});
  }
}

// One slot's bonds of m atoms (slot entries from e0) read from the bond-once list through
// `element`, negated where the atom is the element's second: 0 - u is what that end computes
// from the exactly negated separation (+0 where it is zero). Returns the slots that died.
template <bool Damped, typename Element>
std::int64_t read_bonds(std::size_t m, std::size_t e0, Element element, const double* __restrict b_ex,
                        const double* __restrict b_ey, const double* __restrict b_iu, const double* __restrict b_lu,
                        const double* __restrict b_bf, const double* __restrict b_pw, const double* __restrict b_wx,
                        const double* __restrict b_wy, const std::int32_t* __restrict flip, std::int32_t* __restrict live,
                        double* __restrict ex, double* __restrict ey, double* __restrict iu, double* __restrict lu,
                        double* __restrict bf, double* __restrict pw, double* __restrict wx, double* __restrict wy) {
  std::int64_t died = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t e = e0 + j;
    const bool second = flip[e] != 0;
    const double ux = element(b_ex, j), uy = element(b_ey, j), now = element(b_lu, j);
    ex[j] = second ? 0.0 - ux : ux;
    ey[j] = second ? 0.0 - uy : uy;
    iu[j] = element(b_iu, j);
    lu[j] = now;
    bf[j] = element(b_bf, j);
    pw[j] = element(b_pw, j);
    if constexpr (Damped) {
      const double dvx = element(b_wx, j), dvy = element(b_wy, j);
      wx[j] = second ? 0.0 - dvx : dvx;
      wy[j] = second ? 0.0 - dvy : dvy;
    }
    const double was = live[e];
    live[e] = now != 0.0;
    died += was != now;
  }
  return died;
}

// The bond loops of the vertex pass for the bond-once layout: every slot's bonds read from the list.
template <int S, bool Damped>
std::int64_t chunk_read_bonds(ChunkBonds<S>& ch, std::size_t chunk, std::size_t first, std::size_t nl,
                              const BondRows& rows, const std::int32_t* __restrict read,
                              const std::int32_t* __restrict flip, const OffsetPieces* __restrict pieces,
                              std::int32_t* __restrict live) {
  return for_each_slot_piece<S>(chunk, first, nl, pieces, read, [&](int k, std::size_t j0, std::size_t e, std::size_t m, auto element) {
    return read_bonds<Damped>(m, e, element, rows.ex, rows.ey, rows.iu, rows.lu, rows.bf, rows.pw, rows.wx, rows.wy, flip,
                              live, ch.ex[k] + j0, ch.ey[k] + j0, ch.iu[k] + j0, ch.lu[k] + j0, ch.bf[k] + j0,
                              ch.pw[k] + j0, ch.wx[k] + j0, ch.wy[k] + j0);
  });
}

// Vertex pass over the local atoms. At every atom v: the break check, spring and dashpot of each
// bond slot (fill_bonds: evaluated here, or read from the bond-once list); the angle forces
// k_theta (c - c0 [+ eta dc/dt]) dc/dr on each of its neighbours (push), summed over the slot
// pairs in order; the force on v itself (its bond forces in slot order, minus its angles' end
// forces in pair order; owned v only) and the dashpot power (half of each bond's: its other end
// counts the other half). Owned atoms and ghosts run through the same code: a ghost's pushes must
// be bitwise those its owner computes, and a separately compiled variant may contract
// multiply-adds differently. Chunks in which slots died are added to dead_chunks.
//
// The atoms go in chunks that fit the L1 cache: one loop per slot fills the bonds of the whole
// chunk, then one loop evaluates all angles of every atom, reading the bonds back from the chunk
// and holding the pushes and the self force in registers until each is stored once. Bonds and
// angles in one loop would hold too many values per atom for the vector registers (GCC spilled
// most of them).
template <int S, bool Damped, typename FillBonds>
void vertex_pass(std::size_t begin, std::size_t end, std::size_t nl, std::size_t owned,
                 const std::int32_t* __restrict present, const Coefficients c, double* __restrict fx,
                 double* __restrict fy, double* __restrict push_x, double* __restrict push_y, double* __restrict work,
                 std::vector<std::int32_t>& dead_chunks, FillBonds fill_bonds) {
  ChunkBonds<S> ch;
  for (std::size_t chunk = begin / kChunk, first = begin; first < end; ++chunk, first += kChunk) {
    const std::size_t m = std::min(kChunk, end - first);
    if (fill_bonds(ch, chunk, first)) dead_chunks.push_back(static_cast<std::int32_t>(chunk));
    const std::int32_t* __restrict chunk_present = present + first;
    double* __restrict chunk_work = work + first;
    double *__restrict chunk_push_x = push_x + first, *__restrict chunk_push_y = push_y + first;
    for (std::size_t j = 0; j < m; ++j) {
      double px[S], py[S];
      double sx = 0.0, sy = 0.0, power = 0.0;
#pragma GCC unroll 4
      for (int k = 0; k < S; ++k) {
        px[k] = py[k] = 0.0;
        sx += ch.bf[k][j] * ch.ex[k][j];
        sy += ch.bf[k][j] * ch.ey[k][j];
        power += ch.pw[k][j];
      }
      power *= 0.5;
      int p = 0;
#pragma GCC unroll 4
      for (int k = 0; k < S; ++k)
#pragma GCC unroll 4
        for (int l = k + 1; l < S; ++l, ++p) {
          // From the unit bond vectors e_k, e_l and 1/|u_k|, 1/|u_l| of the bond loop: no divide
          // or sqrt here. dc/du_k = (e_l - c e_k) / |u_k|, and alike for l.
          const double ekx = ch.ex[k][j], eky = ch.ey[k][j], elx = ch.ex[l][j], ely = ch.ey[l][j];
          const double cos = ekx * elx + eky * ely;
          const double tkx = elx - cos * ekx, tky = ely - cos * eky;
          const double tlx = ekx - cos * elx, tly = eky - cos * ely;
          const double alive = chunk_present[p * nl + j] * ch.lu[k][j] * ch.lu[l][j];
          double strain = cos - c.c0;
          if constexpr (Damped) {
            const double cdot = (tkx * ch.wx[k][j] + tky * ch.wy[k][j]) * ch.iu[k][j] +
                                (tlx * ch.wx[l][j] + tly * ch.wy[l][j]) * ch.iu[l][j];
            strain += c.eta * cdot;
            power += alive * c.k_t * c.eta * cdot * cdot;
          }
          const double coef = alive != 0.0 ? -c.k_t * strain : 0.0;
          const double ck = coef * ch.iu[k][j], cl = coef * ch.iu[l][j];
          const double f1x = ck * tkx, f1y = ck * tky, f2x = cl * tlx, f2y = cl * tly;
          px[k] += f1x;
          py[k] += f1y;
          px[l] += f2x;
          py[l] += f2y;
          sx -= f1x + f2x;
          sy -= f1y + f2y;
        }
#pragma GCC unroll 4
      for (int k = 0; k < S; ++k) {
        chunk_push_x[k * nl + j] = px[k];
        chunk_push_y[k * nl + j] = py[k];
      }
      ch.sx[j] = sx;
      ch.sy[j] = sy;
      chunk_work[j] += power;
    }
    const std::size_t owned_here = first < owned ? std::min(m, owned - first) : 0;
    for (std::size_t j = 0; j < owned_here; ++j) {
      fx[first + j] = ch.sx[j];
      fy[first + j] = ch.sy[j];
    }
  }
}

// Adds to the force of owned atom j (of a chunk) its neighbours' pushes, entry(k, j) for slot k, in
// slot order: the force is loaded and stored once.
template <int S, typename Entry>
[[gnu::always_inline]] inline void add_pushes_at(std::size_t j, Entry entry, const double* __restrict push_x,
                                                 const double* __restrict push_y, double* __restrict fx,
                                                 double* __restrict fy) {
  double sx = fx[j], sy = fy[j];
#pragma GCC unroll 4
  for (int k = 0; k < S; ++k) {
    sx += push_x[entry(k, j)];
    sy += push_y[entry(k, j)];
  }
  fx[j] = sx;
  fy[j] = sy;
}

template <int S, typename Entry>
void add_pushes(std::size_t j0, std::size_t j1, Entry entry, const double* __restrict push_x,
                const double* __restrict push_y, double* __restrict fx, double* __restrict fy) {
  for (std::size_t j = j0; j < j1; ++j) add_pushes_at<S>(j, entry, push_x, push_y, fx, fy);
}

// The same for scattered entries, as a scalar loop: vectorised, GCC moves every index through a
// vector register and back (the whole CRN step ran 1.04x slower).
template <int S, typename Entry>
__attribute__((optimize("no-tree-vectorize"))) void add_scattered_pushes(
    std::size_t j0, std::size_t j1, Entry entry, const double* __restrict push_x, const double* __restrict push_y,
    double* __restrict fx, double* __restrict fy) {
  for (std::size_t j = j0; j < j1; ++j) add_pushes_at<S>(j, entry, push_x, push_y, fx, fy);
}

// Adds to every owned atom's self force (written by the vertex pass) the pushes of its neighbours
// in its bond-slot order. Pieces whose slots all have constant offsets load them contiguously.
template <int S>
void gather(std::size_t owned, const std::int32_t* __restrict entry, const OffsetPieces& pieces,
            const double* __restrict push_x, const double* __restrict push_y, double* __restrict fx,
            double* __restrict fy) {
  for (std::size_t chunk = 0, first = 0; first < owned; ++chunk, first += kChunk) {
    for (std::int32_t p = pieces.chunk_start[chunk]; p < pieces.chunk_start[chunk + 1]; ++p) {
      const OffsetPieces::Piece& piece = pieces.pieces[p];
      if (piece.offset[0] == OffsetPieces::kGathered)
        add_scattered_pushes<S>(piece.begin, piece.end, [&](int k, std::size_t j) { return static_cast<std::int64_t>(entry[k * owned + first + j]); },
                      push_x, push_y, fx + first, fy + first);
      else
        add_pushes<S>(piece.begin, piece.end, [&](int k, std::size_t j) { return static_cast<std::int64_t>(first + j) + piece.offset[k]; },
                      push_x, push_y, fx + first, fy + first);
    }
  }
}

}  // namespace

int BondKernel::compute(const AtomState& s, std::span<double> fx, std::span<double> fy,
                        const std::function<void()>& ghosts_ready) {
  const Model& m = p_.model;
  const Coefficients c{box_.length.x, box_.length.y, box_.tilt, m.k_r, m.a, p_.eta * m.k_r,
                       p_.breaking ? m.eps() * m.eps() : INFINITY, m.k_theta, m.cos_theta0, p_.eta};
  const std::size_t nl = local_, owned = static_cast<std::size_t>(domain_.owned);
  const std::size_t in_pass = owned + static_cast<std::size_t>(domain_.near_ghosts);  // (the far ghosts' angles act on ghosts only)
  auto run = [&]<int S, bool Damped, bool PeriodicY>() {
    auto pass = [&](std::size_t begin, std::size_t end, auto fill_bonds) {
      vertex_pass<S, Damped>(begin, end, nl, owned, present_.data(), c, fx.data(), fy.data(), push_x_.data(),
                             push_y_.data(), work_.data(), dead_chunks_, fill_bonds);
    };
    if (p_.layout == KernelLayout::per_atom) {
      auto slots = [&](ChunkBonds<S>& ch, std::size_t chunk, std::size_t first) {
        return chunk_slot_bonds<S, Damped, PeriodicY>(ch, chunk, first, nl, s.x.data(), s.y.data(), s.vx.data(), s.vy.data(),
                                                      neighbour_.data(), neighbour_pieces_.data(), image_x_.data(),
                                                      image_y_.data(), live_.data(), c);
      };
      pass(0, ghost_free_end_, slots);
      if (ghosts_ready) ghosts_ready();
      pass(ghost_free_end_, in_pass, slots);
    } else {
      BondList& b = list_;
      const BondRows rows{b.ex.data(), b.ey.data(), b.iu.data(), b.lu.data(), b.bf.data(), b.pw.data(), b.wx.data(), b.wy.data()};
      auto bonds_then_read = [&](ChunkBonds<S>& ch, std::size_t chunk, std::size_t first) {
        list_bonds<Damped, PeriodicY>(chunk, b.block[chunk], b.atoms.data(), b.size(), b.pieces, s.x.data(), s.y.data(),
                                      s.vx.data(), s.vy.data(), b.image_x.data(), b.image_y.data(), b.live.data(), c,
                                      b.ex.data(), b.ey.data(), b.iu.data(), b.lu.data(), b.bf.data(), b.pw.data(),
                                      b.wx.data(), b.wy.data());
        return chunk_read_bonds<S, Damped>(ch, chunk, first, nl, rows, b.read.data(), b.flip.data(), b.read_pieces.data(),
                                           live_.data());
      };
      pass(0, ghost_free_end_, bonds_then_read);
      if (ghosts_ready) ghosts_ready();
      pass(ghost_free_end_, in_pass, bonds_then_read);
    }
    gather<S>(owned, gather_entry_.data(), gather_pieces_, push_x_.data(),
              push_y_.data(), fx.data(), fy.data());
  };
  auto periodic_y = [&]<int S, bool Damped>() {
    box_.periodic[1] ? run.template operator()<S, Damped, true>() : run.template operator()<S, Damped, false>();
  };
  auto damped = [&]<int S>() {
    p_.damp_angles ? periodic_y.template operator()<S, true>() : periodic_y.template operator()<S, false>();
  };
  dead_chunks_.clear();
  std::vector<double> restored_work;  // (restore is rare: a copy here keeps the hot loop as it is)
  if (skip_next_work_) restored_work = work_;
  slots_ == 3 ? damped.template operator()<3>() : damped.template operator()<4>();
  if (skip_next_work_) work_ = std::move(restored_work);
  skip_next_work_ = false;
  last_breaks_.clear();
  if (!dead_chunks_.empty()) record_breaks(s);
  return static_cast<int>(last_breaks_.size());
}

double BondKernel::slot_dx(const AtomState& s, std::size_t k, std::size_t v) const {
  const std::size_t e = k * local_ + v;
  return s.x[neighbour_[e]] - s.x[v] + (image_x_[e] * box_.length.x + image_y_[e] * box_.tilt);
}

double BondKernel::slot_dy(const AtomState& s, std::size_t k, std::size_t v) const {
  const std::size_t e = k * local_ + v;
  return s.y[neighbour_[e]] - s.y[v] + image_y_[e] * box_.length.y;
}

double BondKernel::angle_energy(const AtomState& s, std::size_t k, std::size_t l, std::size_t v) const {
  const Vec2 u{slot_dx(s, k, v), slot_dy(s, k, v)}, w{slot_dx(s, l, v), slot_dy(s, l, v)};
  const double c = dot(u, w) / std::sqrt(dot(u, u) * dot(w, w));
  return 0.5 * p_.model.k_theta * (c - p_.model.cos_theta0) * (c - p_.model.cos_theta0);
}

void BondKernel::record_breaks(const AtomState& s) {
  // Only the chunks in which slots died: a running crack breaks bonds every few steps, and a scan
  // of the whole domain reads every slot and angle, of the order of a force evaluation.
  const std::size_t slots = static_cast<std::size_t>(slots_), owned = static_cast<std::size_t>(domain_.owned);
  auto atoms = [&](std::int32_t chunk) {
    const std::size_t first = static_cast<std::size_t>(chunk) * kChunk;
    return std::pair(first, std::min(local_, first + kChunk));
  };
  for (const std::int32_t chunk : dead_chunks_) {
    const auto [first, end] = atoms(chunk);
    for (std::size_t k = 0; k < slots; ++k)
      for (std::size_t v = first; v < end; ++v) {
        const std::size_t e = k * local_ + v;
        const std::int32_t b = slot_bond_[e];
        if (b >= 0 && !live_[e] && broken_[b] == 0) {
          broken_[b] = 2;  // broken in this call, until the angle energies are booked
          last_breaks_.push_back(b);
        }
      }
  }
  std::sort(last_breaks_.begin(), last_breaks_.end());
  // The angles that die now held energy that leaves the potential: book it (owned vertices, whose
  // newly broken bonds died in their own chunk).
  for (const std::int32_t chunk : dead_chunks_) {
    const auto [first, end] = atoms(chunk);
    for (std::size_t v = first; v < std::min(end, owned); ++v)
      for (std::size_t k = 0, p = 0; k < slots; ++k)
        for (std::size_t l = k + 1; l < slots; ++l, ++p) {
          if (!present_[p * local_ + v]) continue;
          const auto f1 = broken_[slot_bond_[k * local_ + v]], f2 = broken_[slot_bond_[l * local_ + v]];
          if (f1 == 1 || f2 == 1 || (f1 == 0 && f2 == 0)) continue;
          removed_[static_cast<std::int32_t>(v)] += angle_energy(s, k, l, v);
        }
  }
  for (auto b : last_breaks_) broken_[b] = 1;
}

LocalEnergy BondKernel::energy(const AtomState& s) const {
  LocalEnergy e;
  const Model& m = p_.model;
  const std::size_t slots = static_cast<std::size_t>(slots_);
  for (std::size_t v = 0; v < static_cast<std::size_t>(domain_.owned); ++v) {
    for (std::size_t k = 0; k < slots; ++k) {
      const std::int32_t b = slot_bond_[k * local_ + v];
      if (b < 0) continue;
      const double r = std::hypot(slot_dx(s, k, v), slot_dy(s, k, v));
      e.bond += 0.5 * (broken_[b] || r > m.eps() ? m.broken_bond_energy() : 0.5 * m.k_r * (r - m.a) * (r - m.a));
    }
    for (std::size_t k = 0, p = 0; k < slots; ++k)
      for (std::size_t l = k + 1; l < slots; ++l, ++p)
        if (present_[p * local_ + v] && !broken_[slot_bond_[k * local_ + v]] && !broken_[slot_bond_[l * local_ + v]])
          e.angle += angle_energy(s, k, l, v);
  }
  return e;
}

void BondKernel::set_broken(std::span<const std::uint8_t> local_broken) {
  for (std::size_t b = 0; b < broken_.size(); ++b) broken_[b] = local_broken[b] != 0;
  for (std::size_t e = 0; e < live_.size(); ++e) live_[e] = slot_bond_[e] >= 0 && !broken_[slot_bond_[e]];
  for (std::size_t i = 0; i < list_.size(); ++i) list_.live[i] = list_.bond[i] >= 0 && !broken_[list_.bond[i]];
}

std::int64_t BondKernel::broken_counted() const {
  std::int64_t n = 0;
  for (std::size_t b = 0; b < broken_.size(); ++b) n += bond_counted_[b] && broken_[b];
  return n;
}

ExactSum BondKernel::removed_at_breaks() const {
  ExactSum sum;  // (in any order: the sum is exact)
  for (const auto& [atom, energy] : removed_) sum += energy;
  return sum;
}

std::vector<double> BondKernel::removed_energy() const {
  std::vector<double> dense(local_, 0.0);
  for (const auto& [atom, energy] : removed_) dense[atom] = energy;
  return dense;
}

void BondKernel::set_accumulators(std::span<const double> dashpot_work, std::span<const double> removed,
                                  bool work_includes_next_compute) {
  std::copy(dashpot_work.begin(), dashpot_work.end(), work_.begin());
  removed_.clear();
  for (std::size_t v = 0; v < owned(); ++v)
    if (removed[v] != 0.0) removed_[static_cast<std::int32_t>(v)] = removed[v];
  skip_next_work_ = work_includes_next_compute;
}

double BondKernel::gathered_share() const {
  std::size_t gathered = 0;
  for (const auto& row : neighbour_pieces_)
    for (const auto& piece : row.pieces) gathered += piece.offset[0] == OffsetPieces::kGathered ? piece.end - piece.begin : 0;
  return static_cast<double>(gathered) / static_cast<double>(neighbour_.size());
}

std::size_t BondKernel::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  std::size_t pieces = gather_pieces_.memory_bytes();
  for (const auto& p : neighbour_pieces_) pieces += p.memory_bytes();
  return pieces + list_.memory_bytes() + bytes(neighbour_) + bytes(image_x_) + bytes(image_y_) + bytes(live_) + bytes(slot_bond_) + bytes(present_) +
         bytes(push_x_) + bytes(push_y_) + bytes(gather_entry_) + bytes(work_) + removed_.size() * 32 + bytes(broken_) + bytes(bond_counted_) +
         bytes(last_breaks_) + bytes(dead_chunks_);
}

std::size_t BondKernel::BondList::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  std::size_t total = pieces.memory_bytes();
  for (const auto& p : read_pieces) total += p.memory_bytes();
  for (const auto* row : {&ex, &ey, &iu, &lu, &bf, &pw, &wx, &wy}) total += bytes(*row);
  for (const auto* row : {&atoms, &image_x, &image_y, &live, &bond, &read, &flip}) total += bytes(*row);
  total += bytes(block);
  return total;
}

const char* layout_name(KernelLayout layout) { return layout == KernelLayout::bond_once ? "bond-once" : "per-atom"; }

}  // namespace crnfrac
