#pragma once
// Time integration. Dynamics advances one rank's part of the network with
// semi-implicit (symplectic) Euler: v += dt F(x, v) / m; x += dt v; halo exchange (posted by the
// step, completed inside the next force evaluation once the atoms that need no ghost are done);
// the break check runs at the start of the next force evaluation, i.e. on the updated positions. Grip atoms
// (and any other frozen atom) keep their positions and zero velocity (docs/model.md, Time
// integration). The strip's loading helpers are in strip.hpp.
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "crnfrac/md_kernel.hpp"

namespace crnfrac {

struct DynamicsParams {
  KernelParams kernel;
  double dt = 0.02;
  double tip_origin = 0.0;  // broken-bond x is wrapped into [tip_origin, tip_origin + Lx) for the tip
};

struct Observables {
  std::int64_t step = 0;
  double time = 0.0;
  double kinetic = 0.0, potential = 0.0, dissipated = 0.0, removed_at_breaks = 0.0;
  double exchanged = 0.0;  // a moving window's shifts: energy of the slabs taken out minus the fresh ones put in
  double total() const { return kinetic + potential + dissipated + removed_at_breaks + exchanged; }
  std::int64_t broken_bonds = 0;
  double tip_x = 0.0;  // largest x of a broken bond's reference midpoint (wrapped from tip_origin; 0 if none)
  double momentum_x = 0.0, momentum_y = 0.0;
};

// Global state in global atom and bond order (gathered on every rank, or given to restart).
struct GlobalState {
  std::vector<Vec2> position, velocity;
  std::vector<std::uint8_t> broken;
  std::vector<std::int64_t> break_step;  // per bond: the step whose break check broke it (0: broken at the start), -1 intact
  std::int64_t step = 0;
  // per atom: the dashpot power summed over the steps (times dt: the energy it dissipated), and
  // the angle energy at that vertex dropped when its bonds broke
  std::vector<double> dashpot_work, removed_energy;
  // dashpot_work already holds the power at this step's positions; then work_before_step is
  // the total work without it
  bool work_includes_step = false;
  ExactSum work_before_step;
};

class Dynamics {
public:
  // `net` holds the starting positions (also the reference for periodic images), `frozen` one
  // flag per atom (or empty), `velocity` one per atom (or empty: at rest), `broken` one per bond.
  Dynamics(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
           const DynamicsParams& params, std::span<const std::uint8_t> frozen, std::span<const Vec2> velocity,
           std::span<const std::uint8_t> broken, MPI_Comm comm);
  ~Dynamics();
  Dynamics(const Dynamics&) = delete;
  Dynamics& operator=(const Dynamics&) = delete;

  void step();                        // one time step
  Observables observe();              // collective; valid between steps
  GlobalState gather_state() const;   // collective, full arrays on every rank
  // Positions / broken flags of what this rank owns (atoms) or counts (bonds), with their global
  // indices in ascending order.
  void owned_positions(std::vector<std::int32_t>& index, std::vector<double>& xy) const;
  void counted_broken(std::vector<std::int32_t>& index, std::vector<std::int8_t>& flag) const;
  // Collective: every rank holding a bond has the same broken flag (throws std::logic_error).
  void verify_break_consistency() const;
  void restore(const GlobalState& state);  // positions, velocities, flags, break steps, step counter, accumulators
  // Breaks the given (global) bonds now, between steps, as if their break check had fired at this
  // step (the driven start). Bonds not held here or already broken are ignored. Every rank must
  // pass the same list. The 3-body energy of their angles is not booked in removed_at_breaks.
  void force_break(std::span<const std::int32_t> global_bonds);
  // Collective: this state distributed over another partition. `net`, `angles` and `frozen` must
  // be those this Dynamics was built from. The trajectory goes on bitwise as it would have here
  // (it does not depend on the partition); the phase timers carry over.
  std::unique_ptr<Dynamics> repartitioned(const Network& net, const std::vector<Angle>& angles,
                                          const StripPartition& partition, std::span<const std::uint8_t> frozen) const;

  std::int64_t step_count() const { return step_; }
  double time() const { return static_cast<double>(step_) * params_.dt; }
  const LocalDomain& domain() const { return domain_; }
  const BondKernel& kernel() const { return kernel_; }
  double force_seconds() const { return force_seconds_; }
  double halo_seconds() const { return halo_seconds_; }
  // A Dynamics rebuilt to go on from `previous` (new cuts, a window's shift) keeps its phase
  // timers, so the run's timing table and the load balancer see the whole loop.
  void carry_timers(const Dynamics& previous) {
    force_seconds_ = previous.force_seconds_;
    halo_seconds_ = previous.halo_seconds_;
  }
  std::size_t memory_bytes() const;

private:
  void refresh_forces();
  // Collective: per owned atom the pair (a, b), in global atom order on every rank (`all_index`:
  // the gathered indices of owned_positions).
  std::vector<Vec2> gather_per_atom(std::span<const double> a, std::span<const double> b,
                                    std::span<const std::int32_t> all_index) const;
  MPI_Comm comm_;
  DynamicsParams params_;
  std::size_t global_atoms_ = 0, global_bonds_ = 0;
  double box_x_ = 0.0;
  LocalDomain domain_;
  HaloExchange halo_;
  BondKernel kernel_;
  AtomState state_;
  std::vector<double> fx_, fy_, dt_over_m_;
  std::vector<std::int64_t> break_step_;  // per local bond, -1 intact
  std::vector<std::int32_t> owned_by_index_;  // owned local atoms by ascending global index (output rows)
  std::vector<std::int32_t> local_of_global_bond_;  // built by the first force_break (-1: not held)
  std::vector<double> bond_mid_x_;  // wrapped reference midpoint x of every local bond (tip position)
  bool forces_fresh_ = false;       // fx_/fy_ hold F(x, v) of the current state
  ExactSum work_before_refresh_;  // the owned atoms' dashpot work before this step's forces
  bool restored_work_includes_step_ = false;
  std::int64_t step_ = 0;
  double force_seconds_ = 0.0, halo_seconds_ = 0.0;
};

}  // namespace crnfrac
