#pragma once
// The material of a fracture sample: the moduli that give its c_R and continuum Delta_G
// (docs/model.md, Elastic constants and the Rayleigh speed) and the torus whose uniformly
// strained state stands for the strip's interior (docs/model.md, The strained Rayleigh speed),
// read from the sample's /parameters.
#include <optional>
#include <string>

#include "crnfrac/elastic.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac {

// Was the sample made by `generator` (e.g. "honeycomb")?
bool made_by(const Parameters& parameters, const std::string& generator);
// A numeric /parameters attribute (double or integer), if present.
std::optional<double> number_parameter(const Parameters& parameters, const std::string& key);

// B, mu and density for c_R and the continuum Delta_G: closed forms for a honeycomb, else the
// sample's /parameters B and mu (density from /parameters, else atoms * m / strip area), else
// none. InputError (naming `path`) if the stored moduli were measured with other force constants.
std::optional<ElasticConstants> sample_moduli(const Sample& sample, const std::string& path, const Model& model,
                                              double grip_separation);

// The torus for c_R_strained: the sample file `torus_path` if not empty (the deck's `torus` key;
// InputError unless periodic in x and y); else, for a honeycomb strip, a small honeycomb torus of
// the strip's orientation and bond length (its /parameters `a`, else `a`); else none. A CRN strip cannot be closed back into its torus (the seam's bonds and the
// torus height are not stored), so CRN runs need the `torus` key.
struct StripTorus {
  std::optional<Network> torus;
  bool own = true;  // false: a deck torus with another atom count or length (the same material)
};
StripTorus strip_torus(const std::string& torus_path, const Sample& strip, double a);

}  // namespace crnfrac
