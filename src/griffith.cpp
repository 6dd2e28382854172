#include "crnfrac/griffith.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "crnfrac/error.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/strip.hpp"

namespace crnfrac {

namespace {

// The strip's grip rows, checked for what the Griffith calculation needs.
GripRows grip_lines(const Network& strip) {
  if (strip.box.periodic[1]) throw InputError("Griffith strip: must not be periodic in y");
  if (!strip.box.periodic[0]) throw InputError("Griffith strip: must be periodic in x");
  const GripRows g = grip_rows(strip);
  if (!g.complete()) throw InputError("Griffith strip: needs atoms in both the bottom and the top grip");
  if (!(g.width() > 0.0)) throw InputError("Griffith strip: the top grip must lie above the bottom grip");
  return g;
}

// Maximum flow with unit capacity per bond (both directions) from the contracted source to
// the contracted sink, by shortest augmenting paths (Edmonds-Karp). Node n is the source,
// n + 1 the sink; `side` says which atoms are contracted into them (+1 source, -1 sink).
int unit_max_flow(const Network& net, const std::vector<int>& side) {
  const int n = static_cast<int>(net.atom_count());
  const int source = n, sink = n + 1;
  auto node = [&](std::int32_t atom) { return side[atom] > 0 ? source : side[atom] < 0 ? sink : atom; };
  // Arc list: arc 2e and 2e+1 are the two directions of bond e, each with capacity 1.
  std::vector<int> head, next, first(n + 2, -1), flow;
  for (const Bond& b : net.bonds) {
    const int u = node(b[0]), v = node(b[1]);
    if (u == v) continue;
    for (const auto& [from, to] : {std::pair{u, v}, std::pair{v, u}}) {
      head.push_back(to);
      next.push_back(first[from]);
      first[from] = static_cast<int>(head.size()) - 1;
      flow.push_back(0);
    }
  }
  // Residual capacity of arc a: 1 - flow[a] + flow[a ^ 1] (the reverse arc's flow can be undone).
  auto residual = [&](int a) { return 1 - flow[a] + flow[a ^ 1]; };
  int total = 0;
  std::vector<int> via(n + 2);
  while (true) {
    std::fill(via.begin(), via.end(), -1);
    std::queue<int> frontier;
    frontier.push(source);
    via[source] = std::numeric_limits<int>::max();
    while (!frontier.empty() && via[sink] < 0) {
      const int u = frontier.front();
      frontier.pop();
      for (int a = first[u]; a >= 0; a = next[a])
        if (via[head[a]] < 0 && residual(a) > 0) {
          via[head[a]] = a;
          frontier.push(head[a]);
        }
    }
    if (via[sink] < 0) return total;
    for (int v = sink; v != source; v = head[via[v] ^ 1]) {
      const int a = via[v];
      if (flow[a ^ 1] > 0) --flow[a ^ 1];
      else ++flow[a];
    }
    ++total;
  }
}

}  // namespace

double cut_density(const Network& strip) {
  const GripRows g = grip_lines(strip);
  std::vector<int> side(strip.atom_count(), 0);
  for (std::size_t i = 0; i < strip.atom_count(); ++i) {
    const double y = strip.position[i].y;
    if (y > g.mid() + 0.25 * g.width()) side[i] = 1;
    else if (y < g.mid() - 0.25 * g.width()) side[i] = -1;
  }
  return unit_max_flow(strip, side) / strip.box.length.x;
}

Griffith compute_griffith(const Network& strip, const Model& model, const ElasticConstants& moduli) {
  // A strip of other units (or a malformed box) cannot relax under this model: say so up front.
  const double mean = mean_bond_length(strip);
  if (!(mean > 0.5 * model.a && mean < 2.0 * model.a))
    throw InputError(fmt::format("the mean bond length {:.4g} is far from the model's a = {:.4g}: a strip of other "
                                 "units or a malformed geometry (set a, or check the box and positions)", mean, model.a));
  const GripRows g = grip_lines(strip);
  Griffith out;
  out.W = g.width();
  out.length = strip.box.length.x;
  out.n_b = cut_density(strip);
  out.C_continuum = (moduli.B + moduli.mu) / (2.0 * out.W);

  // Grips held, interior relaxed, at total grip displacement Delta = 0 and +-delta; C is the
  // second difference of the relaxed energy, so a prestressed (CRN) strip works as well.
  const std::vector<Angle> angles = derive_angles(strip);
  const std::vector<std::uint8_t> frozen = grip_mask(strip);
  RelaxOptions held;
  held.frozen = frozen;
  auto relaxed_energy = [&](double delta) {
    Network net = strip;
    for (std::size_t i = 0; i < net.atom_count(); ++i) {
      double& y = net.position[i].y;
      // Grips move rigidly by +-delta/2; the interior starts from the affine field.
      if (net.grip[i] == Grip::top) y += 0.5 * delta;
      else if (net.grip[i] == Grip::bottom) y -= 0.5 * delta;
      else y += delta * (y - g.mid()) / out.W;
    }
    const RelaxResult r = relax(net, angles, model, held);
    if (!r.converged)
      throw std::runtime_error(fmt::format("griffith: strip relaxation did not converge (max force {:g})", r.max_force));
    return r.energy.total();
  };
  const double delta = 1e-3 * out.W;
  const double curvature = relaxed_energy(delta) + relaxed_energy(-delta) - 2.0 * relaxed_energy(0.0);
  out.C_discrete = curvature / (2.0 * out.length * delta * delta);

  const double cost = out.n_b * model.broken_bond_energy();  // 2 gamma per unit crack length
  out.delta_G_discrete = std::sqrt(cost / out.C_discrete);
  out.delta_G_continuum = std::sqrt(cost / out.C_continuum);
  out.delta_G = out.delta_G_discrete;
  return out;
}

}  // namespace crnfrac
