#include "crnfrac/crack.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <queue>
#include <unordered_map>

#include "crnfrac/error.hpp"
#include "crnfrac/rings.hpp"
#include "crnfrac/strip.hpp"

namespace crnfrac {

std::string to_string(CrackOutcome o) {
  switch (o) {
    case CrackOutcome::arrested: return "arrested";
    case CrackOutcome::through: return "through";
    case CrackOutcome::branched: return "branched";
  }
  return "?";
}

LineFit fit_line(std::span<const double> x, std::span<const double> y) {
  const auto n = static_cast<double>(x.size());
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n;
  const double my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  LineFit f;
  f.slope = sxx > 0 ? sxy / sxx : 0.0;
  f.intercept = my - f.slope * mx;
  if (x.size() > 2 && sxx > 0) {
    double ssr = 0;
    for (std::size_t i = 0; i < x.size(); ++i) ssr += std::pow(y[i] - f.intercept - f.slope * x[i], 2);
    f.slope_err = std::sqrt(ssr / (n - 2) / sxx);
  }
  return f;
}

namespace {

// The broken bonds' links. Two broken bonds are *linked* when they share a closed ring: a crack
// runs through the rings it opens, breaking two (or more) bonds of each, so this follows a
// meandering crack of any shape. They are *bridged* when a ring of one shares a bond with a ring of
// the other: the crack went on beyond one intact bond (a ligament left behind when the tip's damage
// ran ahead of it), which the main crack may cross where nothing linked does.
class CrackGraph {
public:
  CrackGraph(const Network& net, std::vector<Vec2> midpoint, std::vector<std::uint8_t> broken)
      : mid_(std::move(midpoint)), broken_(std::move(broken)) {
    const std::size_t m = mid_.size();
    bond_rings_.assign(m, {-1, -1});
    const Adjacency adj = build_adjacency(net);
    auto bond_between = [&](std::int32_t u, std::int32_t v) {
      for (std::int32_t p = adj.offset[u]; p < adj.offset[u + 1]; ++p)
        if (adj.neighbour[p] == v) return adj.bond[p];
      return -1;
    };
    const Rings rings = find_rings(net);
    ring_bonds_.resize(rings.atoms.size());
    for (std::size_t r = 0; r < rings.atoms.size(); ++r) {
      if (rings.open[r]) continue;  // a cut or free edge: not a ring a crack runs through
      const auto& ring = rings.atoms[r];
      for (std::size_t k = 0; k < ring.size(); ++k) {
        const std::int32_t b = bond_between(ring[k], ring[(k + 1) % ring.size()]);
        if (b < 0) continue;
        ring_bonds_[r].push_back(b);
        auto& side = bond_rings_[b];
        (side[0] < 0 ? side[0] : side[1]) = static_cast<std::int32_t>(r);
      }
    }
  }

  // The broken bonds that share a ring with b.
  std::vector<std::int32_t> linked(std::int32_t b) const {
    std::vector<std::int32_t> out;
    for (std::int32_t r : bond_rings_[b])
      if (r >= 0) broken_in(r, b, out);
    return out;
  }

  // The broken bonds not linked to b that lie on a ring next to one of b's rings.
  std::vector<std::int32_t> bridged(std::int32_t b) const {
    std::vector<std::int32_t> own = linked(b), out;
    for (std::int32_t r : bond_rings_[b]) {
      if (r < 0) continue;
      for (std::int32_t side : ring_bonds_[r])
        for (std::int32_t next : bond_rings_[side])
          if (next >= 0 && next != r) broken_in(next, b, out);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    std::erase_if(out, [&](std::int32_t o) { return std::find(own.begin(), own.end(), o) != own.end(); });
    return out;
  }

  bool broken(std::int32_t b) const { return broken_[b] != 0; }
  const std::vector<std::uint8_t>& broken_flags() const { return broken_; }
  const Vec2& midpoint(std::int32_t b) const { return mid_[b]; }

private:
  void broken_in(std::int32_t ring, std::int32_t except, std::vector<std::int32_t>& out) const {
    for (std::int32_t o : ring_bonds_[ring])
      if (o != except && broken_[o]) out.push_back(o);
  }

  std::vector<Vec2> mid_;
  std::vector<std::uint8_t> broken_;
  std::vector<std::array<std::int32_t, 2>> bond_rings_;
  std::vector<std::vector<std::int32_t>> ring_bonds_;
};

std::vector<Vec2> bond_midpoints(const Network& net) {
  std::vector<Vec2> mid(net.bond_count());
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    Vec2 m = net.position[net.bonds[b][0]] + 0.5 * net.bond_vector(b);
    if (net.box.periodic[0]) m.x -= net.box.length.x * std::floor(m.x / net.box.length.x);
    mid[b] = m;
  }
  return mid;
}

// The main crack: from the seed bonds, the path through broken bonds to the furthest (largest x)
// broken bond reachable over links and bridges, crossing as few bridges as possible and, among
// those paths, the shortest (Dijkstra, Euclidean steps between midpoints). Returns the path's bonds.
std::vector<std::int32_t> main_crack_path(const CrackGraph& g, const std::vector<std::int32_t>& seeds) {
  struct Cost {
    int bridges = 0;
    double length = 0;
    auto operator<=>(const Cost&) const = default;
  };
  std::unordered_map<std::int32_t, Cost> cost;
  std::unordered_map<std::int32_t, std::int32_t> prev;
  using Item = std::pair<Cost, std::int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (std::int32_t s : seeds) {
    cost[s] = {};
    queue.push({{}, s});
  }
  std::int32_t tip = seeds.front();
  auto relax_to = [&](std::int32_t from, std::int32_t to, Cost c) {
    auto it = cost.find(to);
    if (it != cost.end() && !(c < it->second)) return;
    cost[to] = c;
    prev[to] = from;
    queue.push({c, to});
  };
  while (!queue.empty()) {
    const auto [c, b] = queue.top();
    queue.pop();
    if (cost[b] < c) continue;
    if (g.midpoint(b).x > g.midpoint(tip).x) tip = b;
    for (std::int32_t o : g.linked(b)) relax_to(b, o, {c.bridges, c.length + norm(g.midpoint(o) - g.midpoint(b))});
    for (std::int32_t o : g.bridged(b)) relax_to(b, o, {c.bridges + 1, c.length + norm(g.midpoint(o) - g.midpoint(b))});
  }
  std::vector<std::int32_t> path{tip};
  while (prev.count(path.back())) path.push_back(prev[path.back()]);
  return path;
}

// A step function on the ascending `grid`: `initial` before the first of n events (at the
// ascending times time_of(i)), value_of(i) from event i on.
template <typename Time, typename Value>
std::vector<double> step_function(std::span<const double> grid, std::size_t n, Time time_of, Value value_of,
                                  double initial) {
  std::vector<double> out(grid.size());
  std::size_t passed = 0;
  for (std::size_t k = 0; k < grid.size(); ++k) {
    while (passed < n && time_of(passed) <= grid[k]) ++passed;
    out[k] = passed ? value_of(passed - 1) : initial;
  }
  return out;
}

}  // namespace

SmoothedRate smoothed_rate(std::span<const double> time, std::span<const double> value, double window, double t0, double t1) {
  SmoothedRate out;
  const int n = static_cast<int>(time.size());
  if (n < 2) return out;
  const double spacing = (time.back() - time.front()) / (n - 1);
  const int half = std::max(1, static_cast<int>(std::lround(0.5 * window / spacing)));
  out.rate.resize(time.size());
  double sum = 0, sum2 = 0;
  int count = 0;
  for (int k = 0; k < n; ++k) {
    const int lo = std::max(0, k - half), hi = std::min(n - 1, k + half);
    out.rate[k] = fit_line(time.subspan(lo, hi - lo + 1), value.subspan(lo, hi - lo + 1)).slope;
    if (time[k] >= t0 && time[k] <= t1) sum += out.rate[k], sum2 += out.rate[k] * out.rate[k], ++count;
  }
  out.samples = count;
  out.mean = count ? sum / count : 0.0;
  out.rms = count ? std::sqrt(std::max(0.0, sum2 / count - out.mean * out.mean)) : 0.0;
  return out;
}

ResistanceReport measure_resistance(std::span<const double> time, std::span<const double> resistance,
                                    double intact_resistance, double width, const CrackReport& crack) {
  if (time.size() != resistance.size() || time.size() < 2 || !(intact_resistance > 0.0))
    throw InputError(fmt::format("resistance measurement: {} times and {} resistances (at least 2 needed), R0 = {}",
                                 time.size(), resistance.size(), intact_resistance));
  ResistanceReport rep;
  rep.final_relative = resistance.back() / intact_resistance;
  std::vector<double> length(time.size());
  for (std::size_t k = 0; k < time.size(); ++k) length[k] = width * (1.0 - intact_resistance / resistance[k]);
  // The same smoothing as dL/dt, so the two rates can be compared point by point.
  const SmoothedRate rate = smoothed_rate(time, length, crack.smoothing_time, crack.window_t0, crack.window_t1);
  rep.samples = rate.samples;
  rep.rate_mean = rate.mean;
  rep.rate_rms = rate.rms;
  return rep;
}

namespace {

// The strip's frame: W and y_mid from the grip rows (without grips, the atoms' extent in y) and
// the end of the sample in x.
void strip_frame(const Network& net, CrackReport& rep) {
  double y_lo = INFINITY, y_hi = -INFINITY, x_hi = -INFINITY;
  for (const Vec2& p : net.position) y_lo = std::min(y_lo, p.y), y_hi = std::max(y_hi, p.y), x_hi = std::max(x_hi, p.x);
  const GripRows rows = grip_rows(net);
  const double y_top = rows.top_atoms ? rows.top : y_hi, y_bottom = rows.bottom_atoms ? rows.bottom : y_lo;
  rep.W = y_top - y_bottom;
  rep.y_mid = 0.5 * (y_top + y_bottom);
  rep.x_end = net.box.periodic[0] ? net.box.length.x : x_hi;
}

// The seed bonds, and the other broken bonds in the order they broke.
struct BreakEvents {
  std::vector<std::int32_t> seeds, events;
};
BreakEvents break_events(std::span<const double> break_time, std::span<const std::uint8_t> seed) {
  BreakEvents out;
  for (std::size_t b = 0; b < seed.size(); ++b) {
    if (seed[b]) out.seeds.push_back(static_cast<std::int32_t>(b));
    else if (break_time[b] != kIntact) out.events.push_back(static_cast<std::int32_t>(b));
  }
  if (out.seeds.empty()) throw InputError("crack measurement: the run has no seed crack");
  std::stable_sort(out.events.begin(), out.events.end(), [&](auto a, auto b) { return break_time[a] < break_time[b]; });
  return out;
}

// The main-crack tip x_tip(t) (rep.tip): the furthest bond of the main path broken by t, one
// point each time it moves forward; returns the damage front (the furthest broken bond anywhere)
// likewise. Damage that ran ahead and became the main crack counts from when it broke.
std::vector<TipPoint> trace_tip(const CrackGraph& graph, const BreakEvents& breaks, const std::vector<std::uint8_t>& on_path,
                                std::span<const double> break_time, CrackReport& rep) {
  rep.x_seed_tip = -INFINITY;
  for (std::int32_t b : breaks.seeds) rep.x_seed_tip = std::max(rep.x_seed_tip, graph.midpoint(b).x);
  double tip_x = rep.x_seed_tip, damage_x = rep.x_seed_tip;
  std::vector<TipPoint> front;
  for (std::int32_t b : breaks.events) {
    const Vec2& p = graph.midpoint(b);
    if (p.x > damage_x) damage_x = p.x, front.push_back({break_time[b], p.x, p.y});
    if (on_path[b] && p.x > tip_x) tip_x = p.x, rep.tip.push_back({break_time[b], p.x, p.y});
  }
  rep.tip_x_final = tip_x;
  rep.t_last_advance = rep.tip.empty() ? 0.0 : rep.tip.back().t;
  return front;
}

// The steady window and v: a linear fit of the tip's advances past the start-up transient and
// short of the end zone; an arrested crack gets v = 0 and the window [0, t_last_advance].
// Returns whether any broken bond reached the end zone (the run's stop rule).
bool fit_velocity(const std::vector<TipPoint>& front, double transient, double margin, double t_end,
                  const CrackOptions& opt, CrackReport& rep) {
  const double window_from = rep.x_seed_tip + transient, window_to = rep.x_end - margin;
  if (window_from >= window_to)
    throw InputError(fmt::format("crack measurement: the sample is too short: the steady window would start at x = {:.4g} "
                                 "(seed tip {:.4g} + transient {:.4g}) but the end zone starts at x = {:.4g}",
                                 window_from, rep.x_seed_tip, transient, window_to));
  const double damage_x = front.empty() ? rep.x_seed_tip : front.back().x;
  const bool reached_end = damage_x >= window_to;
  const double still = t_end - rep.t_last_advance;
  const bool arrested = !reached_end && (still > opt.arrest_fraction * t_end || (opt.arrest_time > 0 && still >= opt.arrest_time));

  // If the main path has too few advances in the window while damage reached the end (the crack
  // ahead is not linked or bridged to the seed's), the damage front gives v instead (docs/model.md,
  // Crack measurements: branches lag, so it is the tip where it differs).
  std::vector<double> ts, xs;
  auto in_window = [&](const std::vector<TipPoint>& points) {
    ts.clear(), xs.clear();
    for (const TipPoint& p : points)
      if (p.x >= window_from && p.x <= window_to) ts.push_back(p.t), xs.push_back(p.x);
  };
  in_window(rep.tip);
  if (reached_end && !arrested && ts.size() < 5) {
    in_window(front);
    rep.v_from_damage_front = true;
  }
  if (arrested) {
    rep.window_t0 = 0, rep.window_t1 = rep.t_last_advance, rep.window_x0 = rep.x_seed_tip, rep.window_x1 = rep.tip_x_final;
  } else if (!reached_end) {
    throw InputError(fmt::format("crack measurement: the crack was still advancing (tip x = {:.4g} at t = {:.4g}) when the "
                                 "run ended at t = {:.4g}, short of the end zone x = {:.4g}: run more steps",
                                 rep.tip_x_final, rep.t_last_advance, t_end, window_to));
  } else if (ts.size() < 5) {
    throw InputError(fmt::format("crack measurement: the steady window (tip between x = {:.4g} and {:.4g}) holds {} "
                                 "advances of the tip, fewer than 5: the sample is too short for a transient of {:.4g}", window_from,
                                 window_to, ts.size(), transient));
  } else {
    const LineFit fit = fit_line(ts, xs);
    rep.v = fit.slope, rep.v_err = fit.slope_err;
    rep.window_t0 = ts.front(), rep.window_t1 = ts.back(), rep.window_x0 = xs.front(), rep.window_x1 = xs.back();
    rep.window_points = static_cast<int>(ts.size());
    for (std::size_t k = 1; k < ts.size(); ++k)
      if (ts[k] - ts[k - 1] > rep.pause_duration) rep.pause_duration = ts[k] - ts[k - 1], rep.pause_t0 = ts[k - 1], rep.pause_x = xs[k - 1];
  }
  return reached_end;
}

// L(t) = eps * broken bonds since t = 0 on a grid of 1001 times, its rate from a moving linear
// regression, and the main tip's velocity oscillation with the same smoothing (docs/model.md,
// Crack measurements: dL/dt oscillates with branching, v much less).
void surface_length(const BreakEvents& breaks, std::span<const double> break_time, double t_end, const CrackOptions& opt,
                    CrackReport& rep) {
  const int grid = 1000;
  rep.dt_grid = t_end / grid;
  const double tau = opt.smoothing_time > 0 ? opt.smoothing_time : rep.v > 0 ? 5 * opt.a / rep.v : 0.05 * t_end;
  for (int k = 0; k <= grid; ++k) rep.time.push_back(k * rep.dt_grid);
  const auto& events = breaks.events;
  rep.length = step_function(
      rep.time, events.size(), [&](std::size_t i) { return break_time[events[i]]; },
      [&](std::size_t i) { return opt.eps * static_cast<double>(i + 1); }, 0.0);
  rep.smoothing_time = tau;
  SmoothedRate rate = smoothed_rate(rep.time, rep.length, tau, rep.window_t0, rep.window_t1);
  rep.length_rate = std::move(rate.rate);
  rep.length_rate_mean = rate.mean;
  rep.length_rate_rms = rate.rms;
  const std::vector<double> tip_on_grid = step_function(
      rep.time, rep.tip.size(), [&](std::size_t i) { return rep.tip[i].t; }, [&](std::size_t i) { return rep.tip[i].x; },
      rep.x_seed_tip);
  rep.tip_rate_rms = smoothed_rate(rep.time, tip_on_grid, tau, rep.window_t0, rep.window_t1).rms;
}

// The main path (flags per bond, seeds included), with the counts of broken bonds on it and off
// the midline.
std::vector<std::uint8_t> main_path(const CrackGraph& graph, const BreakEvents& breaks, const CrackOptions& opt,
                                    CrackReport& rep) {
  std::vector<std::uint8_t> on_path(graph.broken_flags().size(), 0);
  for (std::int32_t b : main_crack_path(graph, breaks.seeds)) on_path[b] = 1;
  for (std::int32_t b : breaks.seeds) on_path[b] = 1;
  rep.broken_total = static_cast<int>(breaks.events.size());
  for (std::int32_t b : breaks.events) {
    rep.main_path_bonds += on_path[b];
    rep.broken_off_midline += std::abs(graph.midpoint(b).y - rep.y_mid) > opt.off_midline_distance;
  }
  return on_path;
}

// The broken bonds off the main path, grouped into linked clusters, longest first.
std::vector<Branch> branches(const CrackGraph& graph, const BreakEvents& breaks, const std::vector<std::uint8_t>& on_path,
                             double margin, const CrackOptions& opt, double x_end) {
  std::vector<Branch> out;
  std::vector<std::uint8_t> done(on_path.size(), 0);
  for (std::int32_t start : breaks.events) {
    if (on_path[start] || done[start]) continue;
    Branch br{0, INFINITY, -INFINITY, 0, false};
    std::vector<std::int32_t> stack{start};
    done[start] = 1;
    while (!stack.empty()) {
      const std::int32_t b = stack.back();
      stack.pop_back();
      ++br.bonds;
      br.x_min = std::min(br.x_min, graph.midpoint(b).x), br.x_max = std::max(br.x_max, graph.midpoint(b).x);
      for (std::int32_t o : graph.linked(b))
        if (!on_path[o] && !done[o]) done[o] = 1, stack.push_back(o);
    }
    br.length = opt.eps * br.bonds;
    // A macro-branch runs alongside the main crack into the end zone, not a few bonds there.
    br.reaches_end = br.x_max >= x_end - margin && br.x_max - br.x_min >= margin;
    out.push_back(br);
  }
  std::stable_sort(out.begin(), out.end(), [](const Branch& a, const Branch& b) { return a.bonds > b.bonds; });
  return out;
}

}  // namespace

CrackReport measure_crack(const Network& net, std::span<const double> break_time, std::span<const std::uint8_t> seed,
                          double t_end, const CrackOptions& opt) {
  const std::size_t m = net.bond_count();
  if (break_time.size() != m || seed.size() != m)
    throw InputError(fmt::format("crack measurement: {} break times and {} seed flags for {} bonds", break_time.size(),
                                 seed.size(), m));
  CrackReport rep;
  strip_frame(net, rep);
  const double transient = opt.transient_length >= 0 ? opt.transient_length : rep.W;
  const double margin = opt.end_margin >= 0 ? opt.end_margin : rep.W / 4;

  const BreakEvents breaks = break_events(break_time, seed);
  std::vector<std::uint8_t> broken(m, 0);
  for (std::int32_t b : breaks.seeds) broken[b] = 1;
  for (std::int32_t b : breaks.events) broken[b] = 1;
  const CrackGraph graph(net, bond_midpoints(net), std::move(broken));
  const std::vector<std::uint8_t> on_path = main_path(graph, breaks, opt, rep);
  const std::vector<TipPoint> front = trace_tip(graph, breaks, on_path, break_time, rep);
  const bool reached_end = fit_velocity(front, transient, margin, t_end, opt, rep);
  surface_length(breaks, break_time, t_end, opt, rep);
  rep.branches = branches(graph, breaks, on_path, margin, opt, rep.x_end);

  const bool macro = std::any_of(rep.branches.begin(), rep.branches.end(), [](const Branch& b) { return b.reaches_end; });
  rep.outcome = macro ? CrackOutcome::branched : reached_end ? CrackOutcome::through : CrackOutcome::arrested;
  return rep;
}

}  // namespace crnfrac
