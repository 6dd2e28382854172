#include "crnfrac/integrator.hpp"

#include "crnfrac/exact_sum.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "crnfrac/error.hpp"
#include "crnfrac/exact_sum.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {

namespace {

// Semi-implicit Euler on n atoms. A function of its own, so that the restrict-qualified
// parameters let GCC vectorise it (local restrict pointers did not).
void symplectic_euler(std::size_t n, double dt, const double* __restrict dt_over_m, const double* __restrict fx,
                      const double* __restrict fy, double* __restrict x, double* __restrict y, double* __restrict vx,
                      double* __restrict vy) {
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += dt_over_m[i] * fx[i];
    vy[i] += dt_over_m[i] * fy[i];
    x[i] += dt * vx[i];
    y[i] += dt * vy[i];
  }
}

// Allgatherv of per-rank arrays of `count_per_item` values each.
template <typename T>
std::vector<T> all_gather(const std::vector<T>& mine, MPI_Datatype type, MPI_Comm comm) {
  const int p = mpi_size(comm);
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(p), offsets(p, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  for (int r = 1; r < p; ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<T> all(offsets[p - 1] + counts[p - 1]);
  MPI_Allgatherv(mine.data(), n, type, all.data(), counts.data(), offsets.data(), type, comm);
  return all;
}

}  // namespace

Dynamics::Dynamics(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
                   const DynamicsParams& params, std::span<const std::uint8_t> frozen, std::span<const Vec2> velocity,
                   std::span<const std::uint8_t> broken, MPI_Comm comm)
    : comm_(comm),
      params_(params),
      global_atoms_(net.atom_count()),
      global_bonds_(net.bond_count()),
      box_x_(net.box.length.x),
      domain_(build_local_domain(net, angles, partition, comm)),
      halo_(domain_, comm),
      kernel_(net, angles, domain_, params.kernel, broken),
      state_(local_state(net, domain_, velocity)) {
  fx_.assign(domain_.owned, 0.0);
  fy_.assign(domain_.owned, 0.0);
  dt_over_m_.resize(domain_.owned);
  for (std::int32_t k = 0; k < domain_.owned; ++k) {
    const bool held = !frozen.empty() && frozen[domain_.global_atom[k]];
    dt_over_m_[k] = held ? 0.0 : params.dt / params.kernel.model.mass;
    if (held) state_.vx[k] = state_.vy[k] = 0.0;
  }
  break_step_.resize(domain_.global_bond.size());
  for (std::size_t b = 0; b < break_step_.size(); ++b) break_step_[b] = kernel_.broken(b) ? 0 : -1;
  owned_by_index_.resize(domain_.owned);
  std::iota(owned_by_index_.begin(), owned_by_index_.end(), 0);
  std::sort(owned_by_index_.begin(), owned_by_index_.end(),
            [&](std::int32_t i, std::int32_t j) { return domain_.global_atom[i] < domain_.global_atom[j]; });
  bond_mid_x_.resize(domain_.global_bond.size());
  for (std::size_t b = 0; b < bond_mid_x_.size(); ++b) {
    const Bond& bond = net.bonds[domain_.global_bond[b]];
    const Vec2 d = net.box.minimum_image(net.position[bond[1]] - net.position[bond[0]]);
    const double mid = net.position[bond[0]].x + 0.5 * d.x;
    // Free ends: no wrap, or a seed bond whose relaxed free-end atom sits just left of x = 0
    // would read as a tip at the right end and stop the run at t = 0.
    bond_mid_x_[b] = net.box.periodic[0] ? params.tip_origin + wrap(mid - params.tip_origin, box_x_) : mid;
  }
  std::array<double*, 4> fields{state_.x.data(), state_.y.data(), state_.vx.data(), state_.vy.data()};
  halo_.exchange(fields);  // ghosts of frozen atoms get their zeroed velocities
}

void Dynamics::refresh_forces() {
  const double t0 = MPI_Wtime();
  double halo = 0.0;
  // The halo exchange posted by step() completes once the ghost-free atoms are done.
  kernel_.compute(state_, fx_, fy_, [&] {
    const double t1 = MPI_Wtime();
    halo_.finish();
    halo = MPI_Wtime() - t1;
  });
  for (const std::int32_t b : kernel_.last_breaks()) break_step_[b] = step_;  // (the breaks were checked on x_n)
  force_seconds_ += MPI_Wtime() - t0 - halo;
  halo_seconds_ += halo;
  forces_fresh_ = true;
  restored_work_includes_step_ = false;
}

void Dynamics::step() {
  if (!forces_fresh_) refresh_forces();
  const double t0 = MPI_Wtime();
  symplectic_euler(static_cast<std::size_t>(domain_.owned), params_.dt, dt_over_m_.data(), fx_.data(), fy_.data(),
                   state_.x.data(), state_.y.data(), state_.vx.data(), state_.vy.data());
  force_seconds_ += MPI_Wtime() - t0;  // the update is part of the compute phase
  const double t1 = MPI_Wtime();
  std::array<double*, 4> fields{state_.x.data(), state_.y.data(), state_.vx.data(), state_.vy.data()};
  halo_.start(fields);  // finished by the next force evaluation
  halo_seconds_ += MPI_Wtime() - t1;
  forces_fresh_ = false;
  ++step_;
}

Observables Dynamics::observe() {
  if (!forces_fresh_) {  // (forces are fresh only if this step was observed already)
    if (!restored_work_includes_step_) work_before_refresh_ = kernel_.dissipation_sum();
    refresh_forces();  // also books breaks of the current positions
  }
  Observables o;
  o.step = step_;
  o.time = time();
  const double m = params_.kernel.model.mass;
  // Exact sums: the totals over the ranks are the same for every partition and rank count.
  enum { kKinetic, kPotential, kWorkBefore, kWorkNow, kRemoved, kMomentumX, kMomentumY, kBroken, kSums };
  std::array<ExactSum, kSums> sum;
  for (std::int32_t i = 0; i < domain_.owned; ++i) {
    // velocity at the full step (v_{n-1/2} + dt/2 a_n): energy error O(dt^2) at eta = 0
    const double ux = state_.vx[i] + 0.5 * dt_over_m_[i] * fx_[i];
    const double uy = state_.vy[i] + 0.5 * dt_over_m_[i] * fy_[i];
    sum[kKinetic] += 0.5 * m * (ux * ux + uy * uy);
    sum[kMomentumX] += m * ux;
    sum[kMomentumY] += m * uy;
  }
  const LocalEnergy e = kernel_.energy(state_);
  sum[kPotential] = e.bond;
  sum[kPotential] += e.angle;
  sum[kWorkBefore] = work_before_refresh_;
  sum[kWorkNow] = kernel_.dissipation_sum();
  sum[kRemoved] = kernel_.removed_at_breaks();
  sum[kBroken] += static_cast<double>(kernel_.broken_counted());
  ExactSum::allreduce(sum, comm_);
  o.kinetic = sum[kKinetic].value();
  o.potential = sum[kPotential].value();
  // the dashpot work up to t_n: the power at t_n counts half (it acts over [t_n, t_n+1])
  o.dissipated = 0.5 * (sum[kWorkBefore].value() + sum[kWorkNow].value()) * params_.dt;
  o.removed_at_breaks = sum[kRemoved].value();
  o.broken_bonds = std::llround(sum[kBroken].value());
  o.momentum_x = sum[kMomentumX].value();
  o.momentum_y = sum[kMomentumY].value();
  double tip = 0.0;  // (tip_origin may be negative: then an empty crack reads 0 too)
  for (std::size_t b = 0; b < bond_mid_x_.size(); ++b)
    if (kernel_.counted_bond(b) && kernel_.broken(b)) tip = std::max(tip, bond_mid_x_[b]);
  MPI_Allreduce(&tip, &o.tip_x, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return o;
}

void Dynamics::owned_positions(std::vector<std::int32_t>& index, std::vector<double>& xy) const {
  index.resize(owned_by_index_.size());
  xy.resize(2 * owned_by_index_.size());
  for (std::size_t k = 0; k < owned_by_index_.size(); ++k) {
    const std::int32_t i = owned_by_index_[k];
    index[k] = domain_.global_atom[i];
    xy[2 * k] = state_.x[i];
    xy[2 * k + 1] = state_.y[i];
  }
}

void Dynamics::counted_broken(std::vector<std::int32_t>& index, std::vector<std::int8_t>& flag) const {
  index.clear();
  flag.clear();
  for (std::size_t b = 0; b < domain_.global_bond.size(); ++b)
    if (kernel_.counted_bond(b)) {
      index.push_back(domain_.global_bond[b]);
      flag.push_back(kernel_.broken(b) ? 1 : 0);
    }
}

std::vector<Vec2> Dynamics::gather_per_atom(std::span<const double> a, std::span<const double> b,
                                            std::span<const std::int32_t> all_index) const {
  std::vector<double> mine(2 * owned_by_index_.size());
  for (std::size_t k = 0; k < owned_by_index_.size(); ++k) {  // in the order of owned_positions
    mine[2 * k] = a[owned_by_index_[k]];
    mine[2 * k + 1] = b[owned_by_index_[k]];
  }
  const auto all = all_gather(mine, MPI_DOUBLE, comm_);
  std::vector<Vec2> out(global_atoms_);
  for (std::size_t k = 0; k < all_index.size(); ++k) out[all_index[k]] = {all[2 * k], all[2 * k + 1]};
  return out;
}

GlobalState Dynamics::gather_state() const {
  GlobalState g;
  std::vector<std::int32_t> idx;
  std::vector<double> xy;
  owned_positions(idx, xy);
  const auto all_idx = all_gather(idx, MPI_INT32_T, comm_);
  const auto all_xy = all_gather(xy, MPI_DOUBLE, comm_);
  g.position.resize(global_atoms_);
  for (std::size_t k = 0; k < all_idx.size(); ++k) g.position[all_idx[k]] = {all_xy[2 * k], all_xy[2 * k + 1]};
  g.velocity = gather_per_atom(state_.vx, state_.vy, all_idx);
  // If observe() already evaluated this step's forces, the work holds their power, which a
  // restart evaluates again without adding it.
  g.work_includes_step = forces_fresh_;
  if (forces_fresh_) {
    g.work_before_step = work_before_refresh_;
    ExactSum::allreduce(std::span(&g.work_before_step, 1), comm_);
  }
  const auto accumulators = gather_per_atom(kernel_.dashpot_work(), kernel_.removed_energy(), all_idx);
  g.dashpot_work.resize(global_atoms_);
  g.removed_energy.resize(global_atoms_);
  for (std::size_t i = 0; i < global_atoms_; ++i) {
    g.dashpot_work[i] = accumulators[i].x;
    g.removed_energy[i] = accumulators[i].y;
  }
  std::vector<std::int32_t> bidx;
  std::vector<std::int8_t> flag;
  counted_broken(bidx, flag);
  const auto all_bidx = all_gather(bidx, MPI_INT32_T, comm_);
  const auto all_flag = all_gather(flag, MPI_INT8_T, comm_);
  std::vector<std::int64_t> steps;
  for (std::size_t b = 0; b < domain_.global_bond.size(); ++b)
    if (kernel_.counted_bond(b)) steps.push_back(break_step_[b]);
  const auto all_steps = all_gather(steps, MPI_INT64_T, comm_);
  g.broken.assign(global_bonds_, 0);
  g.break_step.assign(global_bonds_, -1);
  for (std::size_t k = 0; k < all_bidx.size(); ++k) {
    g.broken[all_bidx[k]] = static_cast<std::uint8_t>(all_flag[k]);
    g.break_step[all_bidx[k]] = all_steps[k];
  }
  g.step = step_;
  return g;
}

void Dynamics::verify_break_consistency() const {
  std::vector<std::int8_t> lo(global_bonds_, 1), hi(global_bonds_, 0);
  for (std::size_t b = 0; b < domain_.global_bond.size(); ++b)
    lo[domain_.global_bond[b]] = hi[domain_.global_bond[b]] = kernel_.broken(b) ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, lo.data(), static_cast<int>(lo.size()), MPI_INT8_T, MPI_MIN, comm_);
  MPI_Allreduce(MPI_IN_PLACE, hi.data(), static_cast<int>(hi.size()), MPI_INT8_T, MPI_MAX, comm_);
  int bad = 0;
  for (std::size_t b = 0; b < global_bonds_; ++b) bad += lo[b] != hi[b];
  MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_SUM, comm_);
  if (bad) throw std::logic_error(fmt::format("{} bonds have different broken flags on different ranks", bad));
}

Dynamics::~Dynamics() { halo_.finish(); }  // (before the fields it writes go)

void Dynamics::restore(const GlobalState& g) {
  halo_.finish();  // a pending exchange would overwrite the restored ghosts
  for (std::size_t k = 0; k < domain_.global_atom.size(); ++k) {
    const auto i = domain_.global_atom[k];
    state_.x[k] = g.position[i].x;
    state_.y[k] = g.position[i].y;
    state_.vx[k] = g.velocity[i].x;
    state_.vy[k] = g.velocity[i].y;
  }
  std::vector<std::uint8_t> broken(domain_.global_bond.size());
  for (std::size_t b = 0; b < broken.size(); ++b) {
    broken[b] = g.broken[domain_.global_bond[b]];
    break_step_[b] = g.break_step[domain_.global_bond[b]];
  }
  kernel_.set_broken(broken);
  std::vector<double> work(domain_.global_atom.size()), removed(work.size());
  for (std::size_t k = 0; k < work.size(); ++k) {
    work[k] = g.dashpot_work[domain_.global_atom[k]];
    removed[k] = g.removed_energy[domain_.global_atom[k]];
  }
  kernel_.set_accumulators(work, removed, g.work_includes_step);
  restored_work_includes_step_ = g.work_includes_step;  // the total before this step's power, on rank 0
  work_before_refresh_ = domain_.rank == 0 ? g.work_before_step : ExactSum{};
  step_ = g.step;
  forces_fresh_ = false;
}

void Dynamics::force_break(std::span<const std::int32_t> global_bonds) {
  if (local_of_global_bond_.empty()) {
    local_of_global_bond_.assign(global_bonds_, -1);
    for (std::size_t b = 0; b < domain_.global_bond.size(); ++b)
      local_of_global_bond_[domain_.global_bond[b]] = static_cast<std::int32_t>(b);
  }
  std::vector<std::uint8_t> broken(domain_.global_bond.size());
  for (std::size_t b = 0; b < broken.size(); ++b) broken[b] = kernel_.broken(b);
  bool changed = false;
  for (const std::int32_t g : global_bonds) {
    const std::int32_t b = local_of_global_bond_[g];
    if (b < 0 || broken[b]) continue;
    broken[b] = 1;
    break_step_[b] = step_;
    changed = true;
  }
  if (!changed) return;
  kernel_.set_broken(broken);
  forces_fresh_ = false;
}

std::unique_ptr<Dynamics> Dynamics::repartitioned(const Network& net, const std::vector<Angle>& angles,
                                                  const StripPartition& partition,
                                                  std::span<const std::uint8_t> frozen) const {
  const GlobalState state = gather_state();
  auto moved = std::make_unique<Dynamics>(net, angles, partition, params_, frozen, std::span<const Vec2>{}, state.broken, comm_);
  moved->restore(state);  // as a restart does, which gives bitwise the uninterrupted run
  moved->carry_timers(*this);
  return moved;
}

std::size_t Dynamics::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return kernel_.memory_bytes() + bytes(state_.x) * 4 + bytes(fx_) + bytes(fy_) + bytes(dt_over_m_) +
         bytes(bond_mid_x_) + bytes(break_step_) + bytes(domain_.global_atom) + bytes(domain_.global_bond);
}

}  // namespace crnfrac
