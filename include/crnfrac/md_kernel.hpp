#pragma once
// The fast force kernel of the fracture engine on one rank's LocalDomain. Positions and
// velocities are structure-of-arrays; the topology is stored per atom in bond slots (the atom's
// bonds by direction, padded to the global maximum degree), slot-major. One vertex
// pass visits every local atom v: it evaluates v's bonds from the positions (break check,
// spring + dashpot) and all angles v is the vertex of, writes the force on v itself (owned v)
// and the force of its angles on each neighbour (its "pushes"); a gather then adds to every owned
// atom its neighbours' pushes in its slot order. A bond is evaluated at both of its ends, from
// exactly negated separations, so both ends see the same r and break it in the same call. Every
// sum runs in an order fixed by the global topology and every term depends only on the
// bitwise-identical positions of its atoms, so forces do not depend on the rank count.
//
// The bond-once layout (KernelLayout::bond_once) evaluates each bond a rank holds once, in a pass
// over a bond list, and the vertex pass reads each slot's bond from it, negated at the bond's
// second atom (0 - u: exactly what that end computes, signed zeros included). The angle loop and
// every sum are the same code in the same order, so both layouts give bitwise the same forces.
#include <climits>
#include <cstdint>
#include <functional>
#include <span>
#include <unordered_map>
#include <vector>

#include "crnfrac/exact_sum.hpp"
#include "crnfrac/halo.hpp"
#include "crnfrac/model.hpp"

namespace crnfrac {

// Per atom: each bond evaluated at both of its ends; bond once: once, in a pass over the bonds.
enum class KernelLayout { per_atom, bond_once };
const char* layout_name(KernelLayout layout);  // "per-atom", "bond-once"

struct KernelParams {
  Model model;
  KernelLayout layout = KernelLayout::per_atom;
  double eta = 0.0;          // Kelvin dashpot eta k_r dr/dt along intact bonds (a time)
  bool damp_angles = false;  // also damp the 3-body term: k_theta (dc + eta d(dc)/dt)
  bool breaking = true;      // bonds with r > eps break (irreversibly) before each force evaluation
};

// Local atoms of a LocalDomain: owned first, then ghosts.
struct AtomState {
  std::vector<double> x, y, vx, vy;
  void resize(std::size_t n) { x.resize(n); y.resize(n); vx.resize(n); vy.resize(n); }
};

// The local atoms of `domain` at the positions of `net` and `velocity` (one per global atom, or
// empty: at rest).
AtomState local_state(const Network& net, const LocalDomain& domain, std::span<const Vec2> velocity = {});

// Sums over the terms this rank counts: half of every bond at each owned end, angles at owned
// vertices (exact sums: their totals over the ranks do not depend on the partition).
struct LocalEnergy {
  ExactSum bond, angle;
};

// The entries of each chunk of atoms by vectors of the bond loop (16 entries from the chunk's
// start), where their index rows stop being i + offset for atoms i: constant offsets load
// contiguously, and a lattice has them for whole levels of atoms. A piece spans entries
// [begin, end) of its chunk; offset[r] is the constant offset of its row r, or all are kGathered
// and the piece loads through the index. A vector of one row where runs of constant offset meet
// is a piece of `runs` runs: offset[r] up to entry run_end[r], the last up to `end`.
struct OffsetPieces {
  static constexpr std::int32_t kGathered = INT32_MIN;
  static constexpr int kMaxRuns = 3;
  struct Piece {
    std::int32_t begin, end;
    std::int32_t offset[4];
    std::int32_t runs;
    std::int32_t run_end[kMaxRuns - 1];
  };
  std::vector<Piece> pieces;
  std::vector<std::int32_t> chunk_start;  // chunk c: pieces[chunk_start[c]] .. pieces[chunk_start[c + 1]]
  std::size_t memory_bytes() const { return pieces.capacity() * sizeof(Piece) + chunk_start.capacity() * sizeof(std::int32_t); }
};

class BondKernel {
public:
  // `reference` is the global network: its positions fix each bond's periodic image shift.
  // `broken` is empty or one flag per global bond.
  BondKernel(const Network& reference, const std::vector<Angle>& angles, const LocalDomain& domain,
             const KernelParams& params, std::span<const std::uint8_t> broken);

  // Breaks bonds with r > eps (if breaking), then writes the forces on the owned atoms.
  // Returns the number of bonds held here that broke in this call. The leading owned atoms bonded
  // only to owned atoms go first; `ghosts_ready` is called before the first atom that reads a
  // ghost, so a halo exchange can complete there while the rest was computed.
  int compute(const AtomState& s, std::span<double> fx, std::span<double> fy,
              const std::function<void()>& ghosts_ready = {});

  LocalEnergy energy(const AtomState& s) const;  // potential energy, broken bonds at the plateau
  // The energy accumulators are kept per atom, so that they move with their atoms to another
  // partition and their totals are exact sums of the same terms on any partition.
  // Per local atom: the dashpot power summed over calls (times dt: the energy it dissipated;
  // counted for owned atoms).
  std::span<const double> dashpot_work() const { return work_; }
  // Per local atom: the angle energy at that vertex dropped when bonds broke (owned atoms).
  std::vector<double> removed_energy() const;
  ExactSum dissipation_sum() const { return exact_sum(dashpot_work().first(owned())); }
  ExactSum removed_at_breaks() const;
  // Restart: the accumulators per local atom. `work_includes_next_compute`: the work already holds
  // the power of the next compute() (the state was saved after this step's forces), which then
  // evaluates it without adding it again.
  void set_accumulators(std::span<const double> dashpot_work, std::span<const double> removed,
                        bool work_includes_next_compute);
  void set_broken(std::span<const std::uint8_t> local_broken);      // one flag per local bond

  std::size_t bond_count() const { return broken_.size(); }
  bool broken(std::size_t local_bond) const { return broken_[local_bond] != 0; }
  bool counted_bond(std::size_t local_bond) const { return bond_counted_[local_bond] != 0; }
  std::int64_t broken_counted() const;  // broken bonds this rank counts (owner of the first atom)
  // Bonds that broke in the last compute() (local bond indices).
  const std::vector<std::int32_t>& last_breaks() const { return last_breaks_; }
  std::size_t memory_bytes() const;
  // Share of the bond-slot entries whose neighbours load through the index, not in constant-offset runs.
  double gathered_share() const;

private:
  void build_bond_list();
  void record_breaks(const AtomState& s);
  std::size_t owned() const { return static_cast<std::size_t>(domain_.owned); }
  // Separation from local atom v to its slot-k neighbour (periodic image included).
  double slot_dx(const AtomState& s, std::size_t k, std::size_t v) const;
  double slot_dy(const AtomState& s, std::size_t k, std::size_t v) const;
  double angle_energy(const AtomState& s, std::size_t k, std::size_t l, std::size_t v) const;

  const LocalDomain& domain_;
  KernelParams p_;
  Box box_;
  std::size_t local_ = 0;  // local atoms (owned + ghosts)
  int slots_ = 0;          // 3 or 4
  std::size_t ghost_free_end_ = 0;  // atoms [0, ghost_free_end_) read no ghost; a multiple of the chunk
  // Slot k of local atom v at [k * local_ + v]. A padding slot (degree below slots_, or a ghost's
  // bond beyond the halo) points at v's own image one box length away along x and is dead.
  std::vector<std::int32_t> neighbour_;
  std::vector<OffsetPieces> neighbour_pieces_;  // per slot: its row of neighbour_ in pieces
  // Per-slot flags are 32-bit like the neighbour index: with byte flags the vectoriser unrolls the
  // hot loops 8-fold (64 bytes per vector) and spills (measured: 1.2x slower).
  using SlotFlag = std::int32_t;
  std::vector<SlotFlag> image_x_, image_y_;     // periodic images to add to x[neighbour] - x[v]
  std::vector<SlotFlag> live_;                  // 1 while the slot's bond is intact
  std::vector<std::int32_t> slot_bond_;         // local bond index, -1 for padding (breaks, energy)
  // Slot pair p = (k, l), k < l, of v at [p * local_ + v]: 1 if the global angle list has that angle.
  std::vector<SlotFlag> present_;
  std::vector<double> push_x_, push_y_;         // force of v's angles on its slot-k neighbour; a zero at the end
  std::vector<std::int32_t> gather_entry_;      // owned atom i, slot k: its entry in push_ at [k * owned + i]
  OffsetPieces gather_pieces_;                  // all slot rows of gather_entry_ together
  std::vector<double> work_;                    // per local atom: dashpot power summed over calls (owned count)
  std::unordered_map<std::int32_t, double> removed_;  // owned vertex: angle energy dropped at breaks (few atoms)
  bool skip_next_work_ = false;
  // per local bond
  std::vector<std::uint8_t> broken_;            // persistent flag, kept in step with live_
  std::vector<std::uint8_t> bond_counted_;
  std::vector<std::int32_t> last_breaks_;
  std::vector<std::int32_t> dead_chunks_;       // chunks in which slots died in the last compute(), ascending

  // Bond-once layout: every bond the vertex pass needs, once, stored at its end of lower local
  // index (or at the end in the pass, if the other is a far ghost), in blocks by chunk of that
  // atom, by slot row then atom; first a dead padding bond (an atom to its own image, like the
  // padding slots).
  struct BondList {
    std::vector<std::int32_t> atoms;              // row 0: first atom, row 1: second atom
    OffsetPieces pieces;                          // of both rows together
    std::vector<SlotFlag> image_x, image_y, live;
    std::vector<std::int32_t> bond;               // local bond index, -1 for padding
    std::vector<std::size_t> block;               // chunk c's elements: [block[c], block[c + 1])
    // From the first atom: unit vector, 1/r, 1 while intact, force along it, dashpot power,
    // relative velocity (angle damping only).
    std::vector<double> ex, ey, iu, lu, bf, pw, wx, wy;
    std::vector<std::int32_t> read;               // per slot entry: its element
    std::vector<SlotFlag> flip;                   // per slot entry: 1 at the element's second atom
    std::vector<OffsetPieces> read_pieces;        // per slot: its row of read in pieces
    std::size_t size() const { return bond.size(); }
    std::size_t memory_bytes() const;
  } list_;
};

}  // namespace crnfrac
