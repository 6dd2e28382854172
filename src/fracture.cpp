// The fracture deck: its keys, their validation and the physics fingerprint a restart must match.
#include "crnfrac/fracture.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "crnfrac/error.hpp"

namespace crnfrac {

namespace {

struct Key {
  std::string name;
  std::function<void(FractureConfig&, const toml::node&, const std::string&)> set;
  std::function<ParameterValue(const FractureConfig&)> get;
};

// A deck number: finite (NaN and infinity are never meaningful values of a key).
double finite_number(const toml::node& n, const std::string& where) {
  const auto v = n.value<double>();
  if (!v) throw InputError(where + ": must be a number");
  if (!std::isfinite(*v)) throw InputError(fmt::format("{}: must be a finite number, got {}", where, *v));
  return *v;
}

Key real(std::string name, double FractureConfig::*field) {
  return {name,
          [field](FractureConfig& c, const toml::node& n, const std::string& where) { c.*field = finite_number(n, where); },
          [field](const FractureConfig& c) { return ParameterValue{c.*field}; }};
}

Key model_real(std::string name, double Model::*field) {
  return {name,
          [field](FractureConfig& c, const toml::node& n, const std::string& where) { c.model.*field = finite_number(n, where); },
          [field](const FractureConfig& c) { return ParameterValue{c.model.*field}; }};
}

Key optional_real(std::string name, std::optional<double> FractureConfig::*field) {
  return {name,
          [field](FractureConfig& c, const toml::node& n, const std::string& where) { c.*field = finite_number(n, where); },
          [field](const FractureConfig& c) { return ParameterValue{(c.*field).value_or(NAN)}; }};
}

Key integer(std::string name, std::int64_t FractureConfig::*field) {
  return {name,
          [field](FractureConfig& c, const toml::node& n, const std::string& where) {
            if (!n.is_integer()) throw InputError(where + ": must be an integer");
            c.*field = *n.value<std::int64_t>();
          },
          [field](const FractureConfig& c) { return ParameterValue{c.*field}; }};
}

Key boolean(std::string name, bool FractureConfig::*field) {
  return {name,
          [field](FractureConfig& c, const toml::node& n, const std::string& where) {
            if (!n.is_boolean()) throw InputError(where + ": must be true or false");
            c.*field = *n.value<bool>();
          },
          [field](const FractureConfig& c) { return ParameterValue{std::int64_t{c.*field}}; }};
}

// frame_fields = ["velocity", "stress", "kinetic_energy"] (any of them, in any order; default none).
Key frame_fields_key() {
  return {"frame_fields",
          [](FractureConfig& c, const toml::node& n, const std::string& where) {
            const std::string allowed = fmt::format("an array of \"{}\"", fmt::join(frame_field_names(), "\", \""));
            const toml::array* list = n.as_array();
            if (!list) throw InputError(fmt::format("{}: must be {}", where, allowed));
            c.frames.fields.clear();
            for (const toml::node& item : *list) {
              const auto name = item.value<std::string>();
              const auto& names = frame_field_names();
              const auto it = name ? std::find(names.begin(), names.end(), *name) : names.end();
              if (it == names.end())
                throw InputError(fmt::format("{}: unknown field {} (allowed: {})", where,
                                             name ? "'" + *name + "'" : "(not a string)", allowed));
              const auto field = static_cast<FrameField>(it - names.begin());
              if (std::find(c.frames.fields.begin(), c.frames.fields.end(), field) == c.frames.fields.end())
                c.frames.fields.push_back(field);
            }
          },
          [](const FractureConfig& c) {
            std::vector<std::string> names;
            for (FrameField f : c.frames.fields) names.push_back(frame_field_names()[static_cast<int>(f)]);
            return ParameterValue{fmt::format("{}", fmt::join(names, ","))};
          }};
}

const std::vector<Key>& keys() {
  static const std::vector<Key> all{
      {"sample",
       [](FractureConfig& c, const toml::node& n, const std::string& where) {
         if (!n.is_string()) throw InputError(where + ": must be a file name");
         c.sample = *n.value<std::string>();
       },
       [](const FractureConfig& c) { return ParameterValue{c.sample}; }},
      {"torus",
       [](FractureConfig& c, const toml::node& n, const std::string& where) {
         if (!n.is_string()) throw InputError(where + ": must be a file name");
         c.torus = *n.value<std::string>();
       },
       [](const FractureConfig& c) { return ParameterValue{c.torus}; }},
      optional_real("delta", &FractureConfig::delta),
      optional_real("delta_ratio", &FractureConfig::delta_ratio),
      real("eta", &FractureConfig::eta),
      boolean("damp_angles", &FractureConfig::damp_angles),
      real("dt", &FractureConfig::dt),
      integer("steps", &FractureConfig::steps),
      model_real("k_theta", &Model::k_theta),
      model_real("k_r", &Model::k_r),
      model_real("a", &Model::a),
      model_real("break_ratio", &Model::break_ratio),
      model_real("mass", &Model::mass),
      real("crack_length", &FractureConfig::crack_length),
      real("drive_speed", &FractureConfig::drive_speed),
      real("drive_length", &FractureConfig::drive_length),
      boolean("breaking", &FractureConfig::breaking),
      boolean("periodic_x", &FractureConfig::periodic_x),
      boolean("relax", &FractureConfig::relax),
      boolean("relax_seeded", &FractureConfig::relax_seeded),
      real("relax_tolerance", &FractureConfig::relax_tolerance),
      integer("relax_steps", &FractureConfig::relax_steps),
      real("window_length", &FractureConfig::window_length),
      real("window_ahead", &FractureConfig::window_ahead),
      real("window_slab", &FractureConfig::window_slab),
      real("stop_margin", &FractureConfig::stop_margin),
      real("arrest_time", &FractureConfig::arrest_time),
      integer("observe_every", &FractureConfig::observe_every),
      integer("snapshot_every", &FractureConfig::snapshot_every),
      integer("checkpoint_every", &FractureConfig::checkpoint_every),
      integer("progress_every", &FractureConfig::progress_every),
      integer("resistance_every", &FractureConfig::resistance_every),
      integer("balance_every", &FractureConfig::balance_every),
      real("balance_threshold", &FractureConfig::balance_threshold),
      boolean("force_dt", &FractureConfig::force_dt),
      frame_fields_key(),
      {"frame_compression",
       [](FractureConfig& c, const toml::node& n, const std::string& where) {
         if (!n.is_integer() || *n.value<std::int64_t>() < 0 || *n.value<std::int64_t>() > 9)
           throw InputError(where + ": must be a deflate level 0 (off) .. 9");
         c.frames.compression = static_cast<int>(*n.value<std::int64_t>());
       },
       [](const FractureConfig& c) { return ParameterValue{std::int64_t{c.frames.compression}}; }},
      {"frame_precision",
       [](FractureConfig& c, const toml::node& n, const std::string& where) {
         const auto v = n.value<std::string>();
         if (!v || (*v != "single" && *v != "double")) throw InputError(where + ": must be \"single\" or \"double\"");
         c.frames.double_precision = *v == "double";
       },
       [](const FractureConfig& c) { return ParameterValue{std::string(c.frames.double_precision ? "double" : "single")}; }},
  };
  return all;
}

const Key* find_key(const std::string& name) {
  for (const Key& k : keys())
    if (k.name == name) return &k;
  return nullptr;
}

std::string allowed_keys() {
  std::string list;
  for (const Key& k : keys()) list += (list.empty() ? "" : ", ") + k.name;
  return list;
}

void set_key(FractureConfig& c, const std::string& name, const toml::node& value, const std::string& where) {
  const Key* key = find_key(name);
  if (!key) throw InputError(fmt::format("{}: unknown key '{}' (allowed: {})", where, name, allowed_keys()));
  key->set(c, value, fmt::format("{}: {}", where, name));
}

}  // namespace

void validate(const FractureConfig& c) {
  validate(c.model);
  if (c.sample.empty()) throw InputError("fracture: no sample: set 'sample' in the deck or --set sample=FILE");
  if (c.delta.has_value() == c.delta_ratio.has_value())
    throw InputError("fracture: give exactly one of 'delta' (total grip displacement) and 'delta_ratio' (Delta/Delta_G)");
  if (c.delta && !(*c.delta >= 0.0)) throw InputError(fmt::format("delta: {} must be >= 0", *c.delta));
  if (c.delta_ratio && !(*c.delta_ratio >= 0.0)) throw InputError(fmt::format("delta_ratio: {} must be >= 0", *c.delta_ratio));
  if (!(c.dt > 0.0)) throw InputError(fmt::format("dt: {} must be > 0", c.dt));
  if (!(c.eta >= 0.0)) throw InputError(fmt::format("eta: {} must be >= 0", c.eta));
  if (c.steps < 0) throw InputError(fmt::format("steps: {} must be >= 0", c.steps));
  if (c.observe_every < 1) throw InputError(fmt::format("observe_every: {} must be >= 1", c.observe_every));
  if (c.snapshot_every < 0) throw InputError(fmt::format("snapshot_every: {} must be >= 0 (0: first and last frame only)", c.snapshot_every));
  if (c.checkpoint_every < 0) throw InputError(fmt::format("checkpoint_every: {} must be >= 0 (0: none)", c.checkpoint_every));
  if (c.progress_every < 0) throw InputError(fmt::format("progress_every: {} must be >= 0 (0: quiet)", c.progress_every));
  if (c.resistance_every < 0)
    throw InputError(fmt::format("resistance_every: {} must be >= 0 (0: no resistance series)", c.resistance_every));
  if (c.balance_every < 0) throw InputError(fmt::format("balance_every: {} must be >= 0 (0: no load balancing)", c.balance_every));
  if (!(c.balance_threshold > 0.0))
    throw InputError(fmt::format("balance_threshold: {} must be > 0 (a fraction of the mean compute time)", c.balance_threshold));
  if (!(c.drive_speed >= 0.0)) throw InputError(fmt::format("drive_speed: {} must be >= 0 (0: no driven start)", c.drive_speed));
  if (!(c.arrest_time >= 0.0)) throw InputError(fmt::format("arrest_time: {} must be >= 0 (0: never stop for arrest)", c.arrest_time));
  if (!(c.drive_length >= 0.0)) throw InputError(fmt::format("drive_length: {} must be >= 0", c.drive_length));
  if ((c.drive_speed > 0.0) != (c.drive_length > 0.0))
    throw InputError(fmt::format("drive_speed = {} and drive_length = {}: a driven start needs both > 0 (or both 0: off)",
                                 c.drive_speed, c.drive_length));
  if (!(c.window_length >= 0.0)) throw InputError(fmt::format("window_length: {} must be >= 0 (0: no moving window)", c.window_length));
  if (!(c.window_ahead > 0.0 || c.window_ahead == -1.0))
    throw InputError(fmt::format("window_ahead: {} must be > 0 (or -1: half the strip)", c.window_ahead));
  if (!(c.window_slab > 0.0 || c.window_slab == -1.0))
    throw InputError(fmt::format("window_slab: {} must be > 0 (or -1: a quarter of the grip separation)", c.window_slab));
  if (c.window_length > 0 && c.periodic_x)
    throw InputError("window_length: a moving window needs free ends (periodic_x = false)");
  if (c.window_length > 0 && c.resistance_every > 0)
    throw InputError(fmt::format("resistance_every: {} with a moving window: R(t) is not defined on a moving window "
                                 "(set resistance_every = 0 or window_length = 0)", c.resistance_every));
  if (c.relax_steps < 0 || c.relax_steps > std::numeric_limits<int>::max() || !(c.relax_tolerance > 0.0))
    throw InputError(fmt::format("relax_steps = {} must be in [0, {}] and relax_tolerance = {} > 0", c.relax_steps,
                                 std::numeric_limits<int>::max(), c.relax_tolerance));
}

// The physics of a run, which a restart must share (not the step limit or output intervals).
std::string physics_fingerprint(const FractureConfig& c, double delta, const Network& sample) {
  return fmt::format("sample_content={:016x} delta={:.17g} eta={:.17g} damp_angles={} dt={:.17g} k_theta={:.17g} k_r={:.17g} a={:.17g} "
                     "break_ratio={:.17g} mass={:.17g} crack_length={:.17g} breaking={} relax={} relax_seeded={} relax_tolerance={:.17g} "
                     "relax_steps={} periodic_x={} drive_speed={:.17g} drive_length={:.17g}",
                     content_hash(sample), delta, c.eta, c.damp_angles, c.dt, c.model.k_theta, c.model.k_r, c.model.a,
                     c.model.break_ratio, c.model.mass, c.crack_length, c.breaking, c.relax, c.relax_seeded, c.relax_tolerance,
                     c.relax_steps, c.periodic_x, c.drive_speed, c.drive_length) +
         (c.window_length > 0 ? fmt::format(" window_length={:.17g} window_ahead={:.17g} window_slab={:.17g}", c.window_length,
                                            c.window_ahead, c.window_slab)
                              : std::string{});
}

const std::vector<std::string>& fracture_keys() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Key& k : keys()) n.push_back(k.name);
    return n;
  }();
  return names;
}

FractureConfig read_fracture_config(const std::string& deck_path, const std::vector<std::string>& overrides) {
  FractureConfig c;
  if (!deck_path.empty()) {
    toml::table deck;
    try {
      deck = toml::parse_file(deck_path);
    } catch (const toml::parse_error& e) {
      throw InputError(fmt::format("{}:{}: {}", deck_path, e.source().begin.line, e.description()));
    }
    for (const auto& [name, value] : deck) set_key(c, std::string(name.str()), value, deck_path);
  }
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError(fmt::format("--set {}: expected key=value (keys: {})", o, allowed_keys()));
    const std::string name = o.substr(0, eq), text = o.substr(eq + 1);
    toml::table parsed;
    try {
      parsed = toml::parse("v = " + text);
    } catch (const toml::parse_error&) {
      parsed = toml::table{{"v", text}};  // a bare word: a string such as a file name
    }
    set_key(c, name, *parsed.get("v"), "--set");
  }
  validate(c);
  return c;
}

Parameters to_parameters(const FractureConfig& c) {
  Parameters p;
  for (const Key& k : keys()) p[k.name] = k.get(c);
  return p;
}

}  // namespace crnfrac
