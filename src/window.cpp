#include "crnfrac/window.hpp"

#include <cmath>
#include <unordered_map>

#include "crnfrac/run_io.hpp"
#include "crnfrac/strip.hpp"

namespace crnfrac {

std::vector<std::uint8_t> seam_bonds(const Network& strip) {
  std::vector<std::uint8_t> open(strip.bond_count());
  for (std::size_t b = 0; b < open.size(); ++b) open[b] = x_image(strip, b) != 0;
  return open;
}

MovingWindow::MovingWindow(const Network& strip, std::span<const Vec2> fresh, const WindowGeometry& geometry,
                           WindowState state)
    : strip_(strip), start_(fresh.begin(), fresh.end()), fresh_(fresh.begin(), fresh.end()), geometry_(geometry),
      state_(std::move(state)), frozen_(strip.atom_count()) {
  image_.resize(strip_.bond_count());
  for (std::size_t b = 0; b < image_.size(); ++b) image_[b] = static_cast<std::int8_t>(x_image(strip_, b));
  gen_ = generations(state_.shifts);
  place_reference();
}

std::vector<std::int32_t> MovingWindow::generations(std::int64_t shifts) const {
  const double lx = strip_.box.length.x, seam = static_cast<double>(shifts) * geometry_.slab;
  std::vector<std::int32_t> gen(strip_.atom_count(), 0);
  for (std::size_t i = 0; i < gen.size(); ++i)
    while (strip_.position[i].x + gen[i] * lx < seam) ++gen[i];
  return gen;
}

bool MovingWindow::live(std::span<const std::int32_t> gen, std::size_t b) const {
  return gen[strip_.bonds[b][1]] == gen[strip_.bonds[b][0]] + image_[b];
}

std::vector<std::uint8_t> MovingWindow::open_bonds() const {
  std::vector<std::uint8_t> open(strip_.bond_count());
  for (std::size_t b = 0; b < open.size(); ++b) open[b] = !live(gen_, b);
  return open;
}

void MovingWindow::set_start(std::span<const Vec2> start) {
  start_.assign(start.begin(), start.end());
  place_reference();
}

void MovingWindow::place_reference() {
  reference_ = strip_;
  const double lx = strip_.box.length.x, buffer_from = seam() + lx - geometry_.slab;
  for (std::size_t i = 0; i < gen_.size(); ++i) {
    reference_.position[i] = gen_[i] == 0 ? start_[i] : Vec2{fresh_[i].x + gen_[i] * lx, fresh_[i].y};
    frozen_[i] = strip_.grip[i] != Grip::none || strip_.position[i].x + gen_[i] * lx >= buffer_from;
  }
}

double MovingWindow::tip_origin() const { return seam() - mean_bond_length(strip_); }

void MovingWindow::shift(GlobalState& g) {
  const std::vector<std::int32_t> old = gen_;
  gen_ = generations(++state_.shifts);
  place_reference();
  std::vector<std::uint8_t> recycled(gen_.size());
  for (std::size_t i = 0; i < gen_.size(); ++i) {
    recycled[i] = gen_[i] != old[i];
    if (!recycled[i]) continue;
    g.position[i] = reference_.position[i];
    g.velocity[i] = {0.0, 0.0};
  }
  for (std::size_t b = 0; b < strip_.bond_count(); ++b) {
    if (!recycled[strip_.bonds[b][0]] && !recycled[strip_.bonds[b][1]]) continue;
    if (live(old, b))
      state_.retired.push_back({static_cast<std::int32_t>(b), old[strip_.bonds[b][0]], g.broken[b] ? g.break_step[b] : -1});
    const bool now = live(gen_, b);
    g.broken[b] = !now;
    g.break_step[b] = now ? -1 : 0;
  }
}

bool MovingWindow::apply(std::unique_ptr<Dynamics>& dyn, const std::vector<Angle>& angles,
                         const StripPartition& partition, DynamicsParams params, MPI_Comm comm) {
  const double lx = strip_.box.length.x;
  if (seam() + geometry_.slab + lx > geometry_.end * (1 + 1e-12)) return false;  // no material left to add
  const Observables before = dyn->observe();
  if (before.tip_x < seam() + lx - geometry_.ahead) return false;
  GlobalState g = dyn->gather_state();
  shift(g);
  params.tip_origin = tip_origin();
  auto next = std::make_unique<Dynamics>(reference_, angles, partition, params, frozen_, std::span<const Vec2>{},
                                         g.broken, comm);
  next->restore(g);
  next->carry_timers(*dyn);
  const Observables after = next->observe();
  state_.exchanged_energy += before.total() - after.total();
  state_.exchanged_momentum_x += before.momentum_x - after.momentum_x;
  state_.exchanged_momentum_y += before.momentum_y - after.momentum_y;
  dyn = std::move(next);
  return true;
}

Observables MovingWindow::observe(Dynamics& dyn) const {
  Observables o = dyn.observe();
  std::int64_t open = 0, retired_broken = 0;
  for (std::size_t b = 0; b < strip_.bond_count(); ++b) open += !live(gen_, b);
  for (const RetiredBond& r : state_.retired) retired_broken += r.break_step >= 0;
  o.broken_bonds += retired_broken - open;
  o.exchanged = state_.exchanged_energy;
  o.momentum_x += state_.exchanged_momentum_x;
  o.momentum_y += state_.exchanged_momentum_y;
  return o;
}

UnrolledHistory MovingWindow::unrolled(const GlobalState& final, std::span<const std::uint8_t> seed, double dt) const {
  const double lx = strip_.box.length.x;
  std::int32_t top = 0;
  for (auto g : gen_) top = std::max(top, g);
  const auto generations = static_cast<std::size_t>(top) + 1;
  // virtual atom of (atom i, generation g) at [g * n + i], -1 if it never existed
  const std::size_t n = strip_.atom_count();
  std::vector<std::int32_t> id(generations * n, -1);
  UnrolledHistory out;
  Network& net = out.reference;
  net.box = strip_.box;
  const double buffer_from = seam() + lx - geometry_.slab;
  net.box.length.x = buffer_from;
  net.box.periodic[0] = false;
  for (std::size_t g = 0; g < generations; ++g)
    for (std::size_t i = 0; i < n; ++i) {
      const double x = strip_.position[i].x + static_cast<double>(g) * lx;
      if (static_cast<std::int32_t>(g) > gen_[i] || x >= buffer_from) continue;
      id[g * n + i] = static_cast<std::int32_t>(net.position.size());
      net.position.push_back({x, strip_.position[i].y});
      net.grip.push_back(strip_.grip[i]);
    }
  std::unordered_map<std::int64_t, std::int64_t> retired;  // (bond, generation) -> break step
  for (const RetiredBond& r : state_.retired) retired[std::int64_t{r.bond} * static_cast<std::int64_t>(generations) + r.generation] = r.break_step;
  std::vector<std::int64_t> break_step;
  for (std::size_t b = 0; b < strip_.bond_count(); ++b) {
    const auto [a0, a1] = strip_.bonds[b];
    for (std::int32_t g0 = 0; g0 <= gen_[a0]; ++g0) {
      const std::int32_t g1 = g0 + image_[b];
      if (g1 < 0 || g1 > gen_[a1]) continue;
      const std::int32_t v0 = id[static_cast<std::size_t>(g0) * n + a0], v1 = id[static_cast<std::size_t>(g1) * n + a1];
      if (v0 < 0 || v1 < 0) continue;  // in the buffer
      std::int64_t step = -1;
      if (g0 == gen_[a0] && g1 == gen_[a1]) {
        step = final.broken[b] ? final.break_step[b] : -1;
      } else if (const auto r = retired.find(std::int64_t{static_cast<std::int64_t>(b)} * static_cast<std::int64_t>(generations) + g0);
                 r != retired.end()) {
        step = r->second;
      }
      net.bonds.push_back({v0, v1});
      break_step.push_back(step);
      out.seed.push_back(g0 == 0 && g1 == 0 && seed[b]);
    }
  }
  out.break_time = break_times(break_step, dt);
  return out;
}

}  // namespace crnfrac
