#pragma once
// Small networks and helpers shared by the fracture-engine tests (test_md_*, test_parallel_*).
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include "crnfrac/fracture.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/strip.hpp"

namespace crnfrac::testing {

// Deterministic pseudo-random number in [-1, 1) from an integer key (splitmix64).
inline double hashed_uniform(std::uint64_t key) {
  std::uint64_t z = key + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-52 - 1.0;
}

inline Network honeycomb(int width, int length, bool torus) {
  HoneycombSpec spec;
  spec.width = width;
  spec.length = length;
  spec.periodic_y = torus;
  return make_honeycomb(spec);
}

// An in-memory gripped honeycomb strip, as run_fracture takes its sample.
inline Sample honeycomb_strip(int width, int length) {
  Sample sample;
  sample.network = honeycomb(width, length, false);
  return sample;
}

// A quiet fracture deck for such a strip (no progress lines); callers set output intervals.
inline FractureConfig honeycomb_run_config(double delta_ratio, std::int64_t steps, double dt) {
  FractureConfig c;
  c.sample = "in-memory honeycomb";
  c.delta_ratio = delta_ratio;
  c.steps = steps;
  c.dt = dt;
  c.progress_every = 0;
  return c;
}

inline void jiggle(Network& net, double amplitude, std::uint64_t seed) {
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    if (!net.grip.empty() && net.grip[i] != Grip::none) continue;
    net.position[i].x += amplitude * hashed_uniform(seed + 2 * i);
    net.position[i].y += amplitude * hashed_uniform(seed + 2 * i + 1);
  }
}

// Renumbers the atoms of `net` by a fixed pseudo-random permutation; the bond list keeps its order,
// so every atom keeps the order of its bonds. Returns the new index of each old atom. The engine
// lays a numbering this disordered out in memory in bands (halo.cpp).
inline std::vector<std::int32_t> renumber_atoms(Network& net, std::uint64_t seed) {
  const std::size_t n = net.atom_count();
  std::vector<std::int32_t> order(n), label(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [seed](std::int32_t i, std::int32_t j) {
    return std::pair(hashed_uniform(seed + i), i) < std::pair(hashed_uniform(seed + j), j);
  });
  for (std::size_t k = 0; k < n; ++k) label[order[k]] = static_cast<std::int32_t>(k);
  const Network original = net;
  for (std::size_t i = 0; i < n; ++i) {
    net.position[label[i]] = original.position[i];
    net.grip[label[i]] = original.grip[i];
  }
  for (auto& bond : net.bonds) bond = {label[bond[0]], label[bond[1]]};
  return label;
}

inline std::vector<Vec2> random_velocities(std::size_t n, double amplitude, std::uint64_t seed) {
  std::vector<Vec2> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = {amplitude * hashed_uniform(seed + 2 * i), amplitude * hashed_uniform(seed + 2 * i + 1)};
  return v;
}

}  // namespace crnfrac::testing
