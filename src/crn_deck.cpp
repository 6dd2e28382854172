#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <toml++/toml.h>

#include "crnfrac/crn.hpp"
#include "crnfrac/error.hpp"

namespace crnfrac {

namespace {

using Setter = std::function<void(const toml::node&, const std::string&)>;

Setter real(double& target) {
  return [&target](const toml::node& node, const std::string& where) {
    const auto v = node.value<double>();
    if (!v) throw InputError(fmt::format("{}: must be a number", where));
    if (!std::isfinite(*v)) throw InputError(fmt::format("{}: must be a finite number, got {}", where, *v));
    target = *v;
  };
}

Setter boolean(bool& target) {
  return [&target](const toml::node& node, const std::string& where) {
    if (!node.is_boolean()) throw InputError(fmt::format("{}: must be true or false", where));
    target = *node.value<bool>();
  };
}

// TOML integers are 64-bit: the range of the target is checked before narrowing, so a value too
// large for it is refused instead of wrapping around.
template <typename Int>
Setter integer(Int& target) {
  return [&target](const toml::node& node, const std::string& where) {
    if (!node.is_integer()) throw InputError(fmt::format("{}: must be an integer", where));
    const std::int64_t v = *node.value_exact<std::int64_t>();
    const auto most = static_cast<std::uint64_t>(std::numeric_limits<Int>::max());
    if (v < 0 || static_cast<std::uint64_t>(v) > most)
      throw InputError(fmt::format("{}: {} must be in [0, {}]", where, v, most));
    target = static_cast<Int>(v);
  };
}

}  // namespace

void read_crn_deck(const std::string& path, CrnOptions& o, Model& m) {
  CrnSchedule& s = o.schedule;
  const std::map<std::string, std::map<std::string, Setter>> keys{
      {"lattice", {{"width", integer(o.width)}, {"length", integer(o.length)}}},
      {"run", {{"seed", integer(o.seed)}}},
      {"switch", {{"min_ring", integer(o.rules.min_ring)}, {"max_ring", integer(o.rules.max_ring)}}},
      {"relax",
       {{"local_radius", integer(o.local_radius)},
        {"local_force_tolerance", real(o.local_fire.force_tolerance)},
        {"local_max_steps", integer(o.local_fire.max_steps)},
        {"reject_stiffness", real(o.local_fire.k_soft)},
        {"sweep_attempts", real(o.sweep_attempts)},
        {"global_force_tolerance", real(o.global_fire.force_tolerance)},
        {"global_max_steps", integer(o.global_fire.max_steps)},
        {"final_force_tolerance", real(o.final_force_tolerance)}}},
      {"schedule",
       {{"kT_randomise", real(s.kT_randomise)},
        {"randomise_switches", real(s.randomise_switches)},
        {"randomise_attempt_limit", real(s.randomise_attempt_limit)},
        {"kT_final", real(s.kT_final)},
        {"cooling_stages", integer(s.cooling_stages)},
        {"stage_attempts", real(s.stage_attempts)},
        {"quench_attempts", real(s.quench_attempts)},
        {"long_bond_rounds", integer(s.long_bond_rounds)},
        {"long_bond_length", real(s.long_bond_length)},
        {"long_bond_keep_hexagons", integer(s.long_bond_keep_hexagons)},
        {"long_bond_keep_crystallites", boolean(s.long_bond_keep_crystallites)}}},
      {"model", {{"a", real(m.a)}, {"k_r", real(m.k_r)}, {"k_theta", real(m.k_theta)}}},
  };
  auto allowed = [&] {
    std::string list;
    for (const auto& [section, entries] : keys)
      for (const auto& entry : entries) list += fmt::format("{}{}.{}", list.empty() ? "" : ", ", section, entry.first);
    return list;
  };
  toml::table deck;
  try {
    deck = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}: {}", path, e.source().begin.line, e.description()));
  }
  for (const auto& [section, node] : deck) {
    const auto known = keys.find(std::string(section.str()));
    if (known == keys.end() || !node.is_table())
      throw InputError(fmt::format("{}: unknown section '{}' (allowed keys: {})", path, section.str(), allowed()));
    for (const auto& [key, value] : *node.as_table()) {
      const auto setter = known->second.find(std::string(key.str()));
      const std::string where = fmt::format("{}: {}.{}", path, section.str(), key.str());
      if (setter == known->second.end())
        throw InputError(fmt::format("{}: unknown key '{}.{}' (allowed keys: {})", path, section.str(), key.str(), allowed()));
      setter->second(value, where);
    }
  }
}

}  // namespace crnfrac
