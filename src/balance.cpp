#include "crnfrac/balance.hpp"

#include <algorithm>
#include <numeric>
#include <utility>

#include "crnfrac/error.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {

std::optional<Imbalance> measure_imbalance(std::int64_t owned, double compute_seconds, double threshold,
                                           double move_seconds, MPI_Comm comm) {
  const int ranks = mpi_size(comm);
  std::vector<double> seconds(ranks), speed(ranks);
  MPI_Allgather(&compute_seconds, 1, MPI_DOUBLE, seconds.data(), 1, MPI_DOUBLE, comm);
  std::vector<std::int64_t> atoms(ranks);
  MPI_Allgather(&owned, 1, MPI_INT64_T, atoms.data(), 1, MPI_INT64_T, comm);
  const double mean = std::accumulate(seconds.begin(), seconds.end(), 0.0) / ranks;
  const auto slowest = std::max_element(seconds.begin(), seconds.end());
  if (ranks == 1 || !(mean > 0.0) || *slowest < (1.0 + threshold) * mean || *slowest - mean < move_seconds) return {};
  for (int r = 0; r < ranks; ++r) speed[r] = static_cast<double>(atoms[r]) / std::max(seconds[r], 1e-3 * mean);
  const double total = std::accumulate(speed.begin(), speed.end(), 0.0);
  Imbalance out{std::vector<double>(ranks), static_cast<int>(slowest - seconds.begin())};
  for (int r = 0; r < ranks; ++r) out.share[r] = std::clamp(speed[r] / total, 0.5 / ranks, 2.0 / ranks);
  const double clamped = std::accumulate(out.share.begin(), out.share.end(), 0.0);
  for (double& s : out.share) s /= clamped;
  return out;
}

StripBalancer::StripBalancer(const Network& net, const std::vector<Angle>& angles, std::span<const std::uint8_t> frozen,
                             StripPartition partition, BalanceOptions options, MPI_Comm comm)
    : net_(net), angles_(angles), frozen_(frozen), partition_(std::move(partition)), options_(options), comm_(comm) {}

bool StripBalancer::after_step(std::unique_ptr<Dynamics>& dyn) {
  if (options_.every <= 0 || partition_.parts == 1 || dyn->step_count() % options_.every != 0) return false;
  const double compute = dyn->force_seconds() - compute_at_check_;
  compute_at_check_ = dyn->force_seconds();
  const auto imbalance = measure_imbalance(dyn->domain().owned, compute, options_.threshold, last_move_seconds_, comm_);
  const int slowest_before = std::exchange(slowest_before_, imbalance ? imbalance->slowest : -1);
  if (!imbalance || imbalance->slowest != slowest_before) return false;
  slowest_before_ = -1;  // the next move needs two out-of-balance checks of the new strips
  const double t0 = MPI_Wtime();
  StripPartition shifted = shift_strips(net_, partition_, imbalance->share);
  try {
    dyn = dyn->repartitioned(net_, angles_, shifted, frozen_);
  } catch (const InputError&) {  // (on every rank) a strip too thin for its ghosts: keep these strips
    options_.every = 0;          // and stop balancing, the strips are as thin as they can be
    return false;
  }
  partition_ = std::move(shifted);
  double elapsed = MPI_Wtime() - t0;
  MPI_Allreduce(MPI_IN_PLACE, &elapsed, 1, MPI_DOUBLE, MPI_MAX, comm_);
  last_move_seconds_ = elapsed;
  move_seconds_ += elapsed;
  ++moves_;
  return true;
}

}  // namespace crnfrac
