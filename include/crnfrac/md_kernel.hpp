#pragma once
// The fast force kernel of the fracture engine on one rank's LocalDomain. Positions and
// velocities are structure-of-arrays. A bond pass evaluates every bond once (separation, 1/r,
// force coefficient); a vertex pass then evaluates, at every local atom, all angles it is the
// vertex of, from its bond slots in global bond order, and sums their force on the atom itself
// (with its bond forces) and on each neighbour; finally every owned atom adds its neighbours'
// contributions in its bond-slot order. Every sum runs in an order fixed by the global topology
// and every term depends only on the bitwise-identical positions of its atoms, so forces do not
// depend on the rank count.
#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/halo.hpp"
#include "crnfrac/model.hpp"

namespace crnfrac {

struct KernelParams {
  Model model;
  double eta = 0.0;          // Kelvin dashpot eta k_r dr/dt along intact bonds (a time)
  bool damp_angles = false;  // also damp the 3-body term: k_theta (dc + eta d(dc)/dt)
  bool breaking = true;      // bonds with r > eps break (irreversibly) before each force evaluation
};

// Local atoms of a LocalDomain: owned first, then ghosts.
struct AtomState {
  std::vector<double> x, y, vx, vy;
  void resize(std::size_t n) { x.resize(n); y.resize(n); vx.resize(n); vy.resize(n); }
};

struct LocalEnergy {  // sums over the terms this rank counts (bond: owner of its first atom; angle: of its vertex)
  double bond = 0.0, angle = 0.0;
};

class BondKernel {
public:
  // `reference` is the global network: its positions fix each bond's periodic image shift.
  // `broken` is empty or one flag per global bond.
  BondKernel(const Network& reference, const std::vector<Angle>& angles, const LocalDomain& domain,
             const KernelParams& params, std::span<const std::uint8_t> broken);

  // Breaks bonds with r > eps (if breaking), then writes the forces on the owned atoms.
  // Returns the number of bonds held here that broke in this call.
  int compute(const AtomState& s, std::span<double> fx, std::span<double> fy);

  LocalEnergy energy(const AtomState& s) const;  // potential energy, broken bonds at the plateau
  // Sum over calls of the dashpot power of the counted terms (times dt: the dissipated energy).
  double dissipation_sum() const;
  double removed_at_breaks() const { return removed_; }  // angle energy dropped when bonds broke, counted
  void set_accumulators(double dissipation_sum, double removed);  // restart: totals (give 0 on all but one rank)
  void set_broken(std::span<const std::uint8_t> local_broken);      // one flag per local bond

  std::size_t bond_count() const { return i0_.size(); }
  std::size_t angle_count() const { return bond1_.size(); }
  bool broken(std::size_t local_bond) const { return broken_[local_bond] != 0; }
  bool counted_bond(std::size_t local_bond) const { return bond_counted_[local_bond] != 0; }
  std::int64_t broken_counted() const;  // broken bonds this rank counts
  // Bonds that broke in the last compute() (local bond indices).
  const std::vector<std::int32_t>& last_breaks() const { return last_breaks_; }
  std::size_t memory_bytes() const;

private:
  void record_breaks();

  const LocalDomain& domain_;
  KernelParams p_;
  Box box_;
  // bonds (local atom indices; image: periodic images to add to x[i1] - x[i0]). The per-bond
  // arrays of this call have one extra dummy bond at [nb] (broken, unit length) for padding.
  std::vector<std::int32_t> i0_, i1_;
  std::vector<std::int8_t> image_x_, image_y_;
  std::vector<double> live_;             // 1 intact, 0 broken: multiplies the bond's force
  std::vector<std::uint8_t> broken_;     // persistent flag, kept in step with live_
  std::vector<std::uint8_t> bond_counted_;
  std::vector<double> dx_, dy_, inv_r_, dvx_, dvy_;  // per-bond separation, 1/r (and relative velocity) of this call
  std::vector<double> bond_f_;               // force on the first atom / separation
  std::vector<double> bond_work_;            // dashpot power summed over calls
  // angles as held by the domain (sign: +1 if the bond points away from the vertex); for the
  // energy and the breaks only
  std::vector<std::int32_t> bond1_, bond2_;
  std::vector<std::int8_t> sign1_, sign2_;
  std::vector<std::uint8_t> angle_counted_;
  // vertex pass, slot-major over all local atoms v (nl of them): bond slot k of v at [k * nl + v]
  // (global bond order, padded to the global maximum degree with the dummy bond), angle of the
  // slot pair p at [p * nl + v] (present if the global angle list has it)
  int slots_ = 0;
  std::vector<std::int32_t> vertex_bond_;
  std::vector<std::int8_t> vertex_sign_;   // +1 if the bond's first atom is v
  std::vector<std::uint8_t> pair_present_;
  std::vector<double> self_x_, self_y_;    // force on v of its bonds and of its angles
  std::vector<double> push_x_, push_y_;    // force of v's angles on its slot-k neighbour; a zero at the end
  std::vector<double> angle_work_;         // damped 3-body power per (pair, vertex), summed over calls
  std::vector<std::int32_t> gather_entry_; // owned atom i, slot k: its entry in push_ at [k * owned + i]
  double dissipation_offset_ = 0.0, removed_ = 0.0;
  std::vector<std::int32_t> last_breaks_;
};

}  // namespace crnfrac
