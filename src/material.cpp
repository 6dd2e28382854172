#include "crnfrac/material.hpp"

#include <fmt/format.h>

#include <cmath>

#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"

namespace crnfrac {

bool made_by(const Parameters& parameters, const std::string& generator) {
  const auto it = parameters.find("generator");
  return it != parameters.end() && std::holds_alternative<std::string>(it->second) &&
         std::get<std::string>(it->second) == generator;
}

std::optional<double> number_parameter(const Parameters& parameters, const std::string& key) {
  const auto it = parameters.find(key);
  if (it == parameters.end()) return std::nullopt;
  if (const double* d = std::get_if<double>(&it->second)) return *d;
  if (const std::int64_t* i = std::get_if<std::int64_t>(&it->second)) return static_cast<double>(*i);
  return std::nullopt;
}

std::optional<ElasticConstants> sample_moduli(const Sample& sample, const std::string& path, const Model& model,
                                              double grip_separation) {
  if (made_by(sample.parameters, "honeycomb")) return honeycomb_elastic(model);
  const auto B = number_parameter(sample.parameters, "B"), mu = number_parameter(sample.parameters, "mu");
  if (!B || !mu) return std::nullopt;
  // The stored moduli belong to the model they were measured with: a run with other force
  // constants would get a wrong c_R and Delta_G.
  for (const auto& [key, value] : {std::pair{"k_r", model.k_r}, {"k_theta", model.k_theta}, {"a", model.a}}) {
    const auto measured_with = number_parameter(sample.parameters, key);
    if (measured_with && *measured_with != value)
      throw InputError(fmt::format("{}: {} = {} in this run, but the sample's moduli B and mu (/parameters, for c_R and "
                                   "Delta_G) were measured with {} = {}: regenerate the sample with this model",
                                   path, key, value, key, *measured_with));
  }
  ElasticConstants m;
  m.B = *B;
  m.mu = *mu;
  const double area = sample.network.box.length.x * grip_separation;
  m.density = number_parameter(sample.parameters, "density").value_or(sample.network.atom_count() * model.mass / area);
  return m;
}

StripTorus strip_torus(const std::string& torus_path, const Sample& strip, double a) {
  if (!torus_path.empty()) {
    StripTorus out{read_sample(torus_path).network};
    const Network& torus = *out.torus;
    if (!(torus.box.periodic[0] && torus.box.periodic[1]))
      throw InputError(torus_path + ": torus: must be periodic in x and y (crnfrac generate --periodic-y)");
    out.own = torus.atom_count() == strip.network.atom_count() &&
              std::abs(torus.box.length.x - strip.network.box.length.x) <= 1e-9 * strip.network.box.length.x;
    return out;
  }
  if (!made_by(strip.parameters, "honeycomb")) return {};
  const auto orientation = strip.parameters.find("orientation");
  const bool armchair = orientation != strip.parameters.end() &&
                        std::holds_alternative<std::string>(orientation->second) &&
                        std::get<std::string>(orientation->second) == "armchair";
  return {make_honeycomb({.width = armchair ? 4 : 8, .length = 4,
                          .orientation = armchair ? Orientation::armchair : Orientation::zigzag, .periodic_y = true,
                          .a = number_parameter(strip.parameters, "a").value_or(a)})};
}

}  // namespace crnfrac
