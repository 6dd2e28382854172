#pragma once
// The fast force kernel of the fracture engine on one rank's LocalDomain. Positions and
// velocities are structure-of-arrays; each bond and angle term is evaluated once into a per-term
// buffer, then every owned atom gathers its contributions in an order fixed by the global
// topology (ascending global bond, then angle index). A term's value depends only on the
// bitwise-identical positions of its atoms, so forces do not depend on the rank count.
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
  double dissipated() const { return dissipated_per_dt_; }   // sum of dashpot power over calls, counted terms
  double last_power() const { return last_power_; }          // its last term
  double removed_at_breaks() const { return removed_; }     // angle energy dropped when bonds broke, counted
  void set_broken(std::span<const std::uint8_t> local_broken);  // one flag per local bond
  void set_accumulators(double dissipated_per_dt, double removed) { dissipated_per_dt_ = dissipated_per_dt; removed_ = removed; }

  std::size_t bond_count() const { return i0_.size(); }
  std::size_t angle_count() const { return vertex_.size(); }
  bool broken(std::size_t local_bond) const { return broken_[local_bond] != 0; }
  bool counted_bond(std::size_t local_bond) const { return bond_counted_[local_bond] != 0; }
  std::int64_t broken_counted() const;  // broken bonds this rank counts
  // Bonds that broke in the last compute() (local bond indices).
  const std::vector<std::int32_t>& last_breaks() const { return last_breaks_; }
  std::size_t memory_bytes() const;

private:
  void record_breaks(const AtomState& s);

  const LocalDomain& domain_;
  KernelParams p_;
  // bonds (local atom indices; shift: periodic image offset added to x[i1] - x[i0])
  std::vector<std::int32_t> i0_, i1_;
  std::vector<double> shift_x_, shift_y_;
  std::vector<double> live_;             // 1 intact, 0 broken: multiplies the bond's force
  std::vector<std::uint8_t> broken_;     // persistent flag, kept in step with live_
  std::vector<std::uint8_t> bond_counted_;
  std::vector<double> dx_, dy_, dvx_, dvy_;  // per-bond separation (and relative velocity) of this call
  std::vector<double> bond_fx_, bond_fy_;    // force on the first atom; one extra zero slot at the end
  // angles (bonds by local index; sign: +1 if the bond points from the vertex, else -1)
  std::vector<std::int32_t> vertex_, bond1_, bond2_;
  std::vector<double> sign1_, sign2_;
  std::vector<std::uint8_t> angle_counted_;
  std::vector<double> angle_f_x_, angle_f_y_;  // [2a] on end1, [2a+1] on end2; one extra zero slot
  std::vector<double> vertex_fx_, vertex_fy_;  // per local atom: minus the sum over its angles, in order
  // gather lists, slot-major: entry k of owned atom i at [k * owned + i]
  int bond_slots_ = 0, angle_slots_ = 0;
  std::vector<std::int32_t> bond_entry_, angle_entry_;
  std::vector<double> bond_entry_sign_;
  double dissipated_per_dt_ = 0.0, removed_ = 0.0, last_power_ = 0.0;
  std::vector<std::int32_t> last_breaks_;
};

}  // namespace crnfrac
