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
  // bonds (local atom indices; image: periodic images to add to x[i1] - x[i0])
  std::vector<std::int32_t> i0_, i1_;
  std::vector<std::int8_t> image_x_, image_y_;
  std::vector<double> live_;             // 1 intact, 0 broken: multiplies the bond's force
  std::vector<std::uint8_t> broken_;     // persistent flag, kept in step with live_
  std::vector<std::uint8_t> bond_counted_;
  std::vector<double> dx_, dy_, inv_r_, dvx_, dvy_;  // per-bond separation, 1/r (and relative velocity) of this call
  std::vector<double> bond_fx_, bond_fy_;    // force on the first atom; one extra zero slot at the end
  std::vector<double> bond_work_;            // dashpot power summed over calls
  // angles (bonds by local index; sign: +1 if the bond points away from the vertex, else -1)
  std::vector<std::int32_t> bond1_, bond2_;
  std::vector<std::int8_t> sign1_, sign2_;
  std::vector<std::uint8_t> angle_counted_;
  std::vector<double> angle_f_x_, angle_f_y_;  // [a] on end1, [na + 1 + a] on end2; zeros at [na], [2na + 1]
  std::vector<double> angle_work_;             // damped 3-body power summed over calls (if damped)
  // gather lists, slot-major: entry k of owned atom i at [k * owned + i]
  int vertex_slots_ = 0, bond_slots_ = 0, angle_slots_ = 0;
  std::vector<std::int32_t> vertex_entry_, bond_entry_, angle_entry_;
  std::vector<std::int8_t> bond_entry_sign_;
  double dissipation_offset_ = 0.0, removed_ = 0.0;
  std::vector<std::int32_t> last_breaks_;
};

}  // namespace crnfrac
