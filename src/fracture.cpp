#include "crnfrac/fracture.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "crnfrac/balance.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/griffith.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/run_io.hpp"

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
      real("relax_tolerance", &FractureConfig::relax_tolerance),
      integer("relax_steps", &FractureConfig::relax_steps),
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
  if (c.relax_steps < 0 || c.relax_steps > std::numeric_limits<int>::max() || !(c.relax_tolerance > 0.0))
    throw InputError(fmt::format("relax_steps = {} must be in [0, {}] and relax_tolerance = {} > 0", c.relax_steps,
                                 std::numeric_limits<int>::max(), c.relax_tolerance));
}

// The physics of a run, which a restart must share (not the step limit or output intervals).
std::string fingerprint(const FractureConfig& c, double delta) {
  return fmt::format("sample={} delta={:.17g} eta={:.17g} damp_angles={} dt={:.17g} k_theta={:.17g} k_r={:.17g} a={:.17g} "
                     "break_ratio={:.17g} mass={:.17g} crack_length={:.17g} breaking={} relax={} relax_tolerance={:.17g} "
                     "relax_steps={} periodic_x={} drive_speed={:.17g} drive_length={:.17g}",
                     c.sample, delta, c.eta, c.damp_angles, c.dt, c.model.k_theta, c.model.k_r, c.model.a,
                     c.model.break_ratio, c.model.mass, c.crack_length, c.breaking, c.relax, c.relax_tolerance,
                     c.relax_steps, c.periodic_x, c.drive_speed, c.drive_length);
}

// The midline bonds (crossing y_mid) past the seed with reference midpoint x < `to`, by x: the
// bonds a driven start cuts.
std::vector<std::pair<double, std::int32_t>> driven_bonds(const Network& net, const std::vector<std::uint8_t>& seed, double to) {
  const std::vector<std::uint8_t> midline = seed_crack(net, to);
  std::vector<std::pair<double, std::int32_t>> out;
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    if (!midline[b] || seed[b]) continue;
    const double x = net.position[net.bonds[b][0]].x + 0.5 * net.bond_vector(b).x;
    out.push_back({x - net.box.length.x * std::floor(x / net.box.length.x), static_cast<std::int32_t>(b)});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Surface-wave speed of `torus` strained by diag(1, 1 + strain_yy), measured on rank 0 and
// broadcast; NaN without a torus, or (with a warning) if a relaxation fails to converge. A strain
// the lattice cannot support (no surface wave, lost ellipticity) is refused as an input error.
double strained_rayleigh_speed(const std::optional<Network>& torus, const Model& model, double strain_yy, MPI_Comm comm) {
  double c = NAN;
  if (!torus) return c;
  std::optional<std::string> error;
  if (is_root(comm)) {
    try {
      c = surface_wave(measure_incremental_moduli(*torus, model, {1.0, 0.0, 1.0 + strain_yy})).c_R;
    } catch (const InputError& e) {
      error = fmt::format("c_R_strained at strain_yy = {:.4g}: {}", strain_yy, e.what());
    } catch (const std::runtime_error& e) {
      fmt::print(stderr, "warning: c_R_strained unknown: {}\n", e.what());
    }
  }
  raise_if_any(comm, error);
  MPI_Bcast(&c, 1, MPI_DOUBLE, 0, comm);
  return c;
}

struct PhaseTimes {
  double forces = 0, halo = 0, output = 0, other = 0;
};

void print_timing(const PhaseTimes& t, double total, double atom_steps_per_s, int ranks, MPI_Comm comm) {
  const double mine[4] = {t.forces, t.halo, t.output, total - t.forces - t.halo - t.output};
  double lo[4], hi[4], sum[4];
  MPI_Allreduce(mine, lo, 4, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(mine, hi, 4, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(mine, sum, 4, MPI_DOUBLE, MPI_SUM, comm);
  if (!is_root(comm)) return;
  fmt::print(stderr, "\nLoop time {:.4g} s on {} ranks; performance {:.4g} atom-steps/s ({:.4g} per rank)\n", total,
             ranks, atom_steps_per_s, atom_steps_per_s / ranks);
  fmt::print(stderr, "{:<8} | {:>10} {:>10} {:>10} | {:>6}\n", "Section", "min time", "avg time", "max time", "%total");
  const char* names[4] = {"Forces", "Halo", "Output", "Other"};
  for (int k = 0; k < 4; ++k)
    fmt::print(stderr, "{:<8} | {:>10.4g} {:>10.4g} {:>10.4g} | {:>6.2f}\n", names[k], lo[k], sum[k] / ranks, hi[k],
               total > 0 ? 100.0 * sum[k] / ranks / total : 0.0);
}

}  // namespace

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

FractureResult run_fracture(const FractureConfig& config, const Sample& sample,
                            const std::optional<ElasticConstants>& moduli, const std::string& output, bool restart,
                            MPI_Comm comm, const std::optional<Network>& torus) {
  validate(config);
  const Model& model = config.model;
  const int ranks = mpi_size(comm);
  const bool root = is_root(comm);
  auto say = [&](const std::string& text) { if (root) fmt::print(stderr, "{}", text); };

  const double dt_max = stable_dt(model, config.eta);
  if (config.dt > dt_max) {
    const std::string what = fmt::format("dt: {} exceeds the stability estimate {:.4g} of semi-implicit Euler at eta = {} "
                                         "(physics.md section 1)", config.dt, dt_max, config.eta);
    if (!config.force_dt) throw InputError(what + "; set force_dt = true to run anyway");
    say("warning: " + what + "\n");
  }

  Network net = sample.network;
  const auto [bottom, top] = grip_levels(net, config.sample);
  const double W = top - bottom, Lx = net.box.length.x;
  if (!net.box.periodic[0]) throw InputError(config.sample + ": fracture strips must be periodic in x");
  if (net.box.periodic[1]) throw InputError(config.sample + ": the sample is periodic in y: fracture needs a gripped strip");

  // Derived: c_R and Delta_G (the Griffith strip relaxation runs on rank 0).
  FractureResult result;
  result.delta_G = NAN;
  result.c_R = NAN;
  if (moduli) {
    ElasticConstants m = *moduli;
    complete_wave_speeds(m);
    result.c_R = m.c_R;
    double g = NAN;
    std::optional<std::string> error;
    if (root) {
      try {
        g = compute_griffith(net, model, m).delta_G;
      } catch (const InputError& e) {
        error = e.what();
      }
    }
    raise_if_any(comm, error);
    MPI_Bcast(&g, 1, MPI_DOUBLE, 0, comm);
    result.delta_G = g;
  }
  if (config.delta_ratio && !std::isfinite(result.delta_G))
    throw InputError(config.sample + ": delta_ratio needs Delta_G, but the sample has no moduli (not a honeycomb and no "
                     "/parameters B and mu): give delta instead");
  const double delta = config.delta ? *config.delta : *config.delta_ratio * result.delta_G;
  result.delta = delta;
  result.strain_yy = delta / W;
  const double crack_length = config.crack_length < 0 ? W : config.crack_length;
  const double margin = config.stop_margin < 0 ? 0.25 * W : config.stop_margin;
  // Free ends: one tip running right from the seed at the left end. Periodic x: the seed has a
  // second tip running left (and wrapping); x is measured from the point opposite the seed's
  // centre, so the right tip is the furthest broken bond and the tips meet at that point.
  const double tip_origin = config.periodic_x ? 0.5 * crack_length - 0.5 * Lx : 0.0;
  const double stop_at = tip_origin + Lx - margin;
  if (!config.periodic_x) net = open_ends(net);
  const std::string print = fingerprint(config, delta);

  // Initial state: affine strain, seed crack, static relaxation with breaking off.
  const auto angles = derive_angles(net);
  const auto grips = grip_mask(net);
  Network start = net;
  apply_affine_strain(start, delta);
  const double stretch = max_stretch(start, model);
  if (stretch >= 1.0)
    throw InputError(fmt::format("delta: {:.6g} (= {:.4g} Delta_G) stretches the uniformly strained sample to r = {:.4g} eps: "
                                 "bonds would break before the crack runs; use a smaller delta (this sample holds about {:.4g})",
                                 delta, delta / result.delta_G, stretch,
                                 delta * (model.break_ratio - 1.0) / (stretch * model.break_ratio - 1.0)));
  result.c_R_strained = strained_rayleigh_speed(torus, model, result.strain_yy, comm);
  std::vector<std::uint8_t> seed = seed_crack(start, crack_length);
  const std::vector<std::pair<double, std::int32_t>> driven =
      config.drive_speed > 0 ? driven_bonds(start, seed, crack_length + config.drive_length)
                             : std::vector<std::pair<double, std::int32_t>>{};
  std::int64_t seeded = 0;
  for (auto s : seed) seeded += s;
  Checkpoint resume;
  if (restart) {
    resume = read_latest_checkpoint(output);
    if (resume.fingerprint != print)
      throw InputError(fmt::format("{}: --restart with different physics than the checkpointed run:\n  checkpoint: {}\n  now:        {}",
                                   output, resume.fingerprint, print));
    if (resume.reference.size() != net.atom_count() || resume.state.broken.size() != net.bond_count())
      throw InputError(output + ": the checkpoint does not match the sample's size");
    start.position = resume.reference;
  } else if (config.relax) {
    std::vector<double> xy(2 * start.atom_count());
    std::optional<std::string> error;
    if (root) {
      RelaxOptions options;
      options.force_tolerance = config.relax_tolerance;
      options.max_steps = static_cast<int>(config.relax_steps);
      options.frozen = grips;
      options.broken = seed;
      // Breaking off: bonds past eps keep their linear force (evaluate() would drop it and let the
      // seed unzip statically); they break at the first step of the run instead.
      Model unbreakable = model;
      unbreakable.break_ratio = 1e6;
      const RelaxResult r = relax(start, angles, unbreakable, options);
      fmt::print(stderr, "relaxed the strained, seeded strip: {} steps, max force {:.3g}{}\n", r.steps, r.max_force,
                 r.converged ? "" : " (not converged: continuing)");
      for (std::size_t i = 0; i < start.atom_count(); ++i) {
        xy[2 * i] = start.position[i].x;
        xy[2 * i + 1] = start.position[i].y;
      }
    }
    raise_if_any(comm, error);
    MPI_Bcast(xy.data(), static_cast<int>(xy.size()), MPI_DOUBLE, 0, comm);
    for (std::size_t i = 0; i < start.atom_count(); ++i) start.position[i] = {xy[2 * i], xy[2 * i + 1]};
  }

  const StripPartition partition = partition_strips(start, ranks, comm);
  DynamicsParams params;
  params.kernel.model = model;
  params.kernel.eta = config.eta;
  params.kernel.damp_angles = config.damp_angles;
  params.kernel.breaking = config.breaking;
  params.dt = config.dt;
  params.tip_origin = tip_origin;
  auto dyn = std::make_unique<Dynamics>(start, angles, partition, params, grips, std::span<const Vec2>{}, seed, comm);
  StripBalancer balancer(start, angles, grips, partition, {config.balance_every, config.balance_threshold}, comm);
  {
    const std::int64_t mine[2] = {dyn->domain().owned, dyn->domain().ghosts()};
    std::vector<std::int64_t> all(2 * ranks);
    MPI_Gather(mine, 2, MPI_INT64_T, all.data(), 2, MPI_INT64_T, 0, comm);
    std::string table;
    for (int r = 0; r < ranks; ++r) table += fmt::format(" {}:{}+{}", r, all[2 * r], all[2 * r + 1]);
    say(fmt::format("{} atoms, {} bonds in {} strips (METIS on {} columns): edge cut {} bonds, imbalance {:.2f}%\n"
                    "  owned+ghost atoms per rank:{}\n", net.atom_count(), net.bond_count(), ranks, partition.columns,
                    partition.edge_cut, 100 * partition.imbalance, table));
    say(fmt::format("Delta = {:.6g} (Delta_G = {:.6g}, ratio {:.4g}), W = {:.6g}, seed crack {:.4g} ({} bonds), c_R = {:.5g}, "
                    "dt = {} (limit {:.3g})\n", delta, result.delta_G, delta / result.delta_G, W, crack_length, seeded,
                    result.c_R, config.dt, dt_max));
    if (std::isfinite(result.c_R_strained))
      say(fmt::format("uniformly strained strip (strain_yy = {:.4g}): c_R_strained = {:.5g}{}\n", result.strain_yy,
                      result.c_R_strained,
                      std::isfinite(result.c_R) ? fmt::format(" ({:.4f} c_R)", result.c_R_strained / result.c_R) : ""));
    else if (!torus)
      say("c_R_strained unknown: no torus for the strained strip (set 'torus' in the deck)\n");
  }

  ObservableSeries series;
  if (restart) {
    dyn->restore(resume.state);
    series = resume.series;
  }
  Parameters parameters = to_parameters(config);
  parameters["delta_resolved"] = delta;
  parameters["delta_G"] = result.delta_G;
  parameters["c_R"] = result.c_R;
  parameters["strain_yy"] = result.strain_yy;
  parameters["c_R_strained"] = result.c_R_strained;
  parameters["grip_separation"] = W;
  parameters["crack_length_resolved"] = crack_length;
  parameters["dt_stability_estimate"] = dt_max;
  parameters["ranks"] = std::int64_t{ranks};
  parameters["edge_cut"] = partition.edge_cut;
  RunFile file(output, comm, net, parameters, restart, restart ? resume.frames : 0);

  PhaseTimes times;
  const double loop_start = MPI_Wtime();
  const std::int64_t first_step = dyn->step_count();
  bool stop = false;
  std::int64_t last_observed = series.step.empty() ? -1 : series.step.back(), last_frame = file.last_frame_step();
  // Arrest: no new break for arrest_time, counted from the last observed change (also on restart).
  const double drive_end = config.drive_speed > 0 ? config.drive_length / config.drive_speed : 0.0;
  std::int64_t last_broken = series.broken_bonds.empty() ? -1 : series.broken_bonds.back();
  double last_break_time = 0.0;
  for (std::size_t k = series.size(); k-- > 1;)
    if (series.broken_bonds[k] != series.broken_bonds[k - 1]) { last_break_time = series.time[k]; break; }
  auto record = [&](bool final) {
    const std::int64_t s = dyn->step_count();
    if ((s % config.observe_every == 0 || final) && s != last_observed) {
      const Observables o = dyn->observe();
      series.add(o);
      last_observed = s;
      result.final = o;
      if (o.tip_x >= stop_at) stop = result.tip_reached_end = true;
      if (o.broken_bonds != last_broken) last_broken = o.broken_bonds, last_break_time = o.time;
      if (config.arrest_time > 0 && o.time >= drive_end + config.arrest_time &&
          o.time - last_break_time >= config.arrest_time)
        stop = result.arrested = true;
    }
    const double t0 = MPI_Wtime();  // output time: frames and checkpoints (observing is compute)
    if (((config.snapshot_every > 0 && s % config.snapshot_every == 0) || s == 0 || final) && s != last_frame) {
      dyn->verify_break_consistency();  // every copy of every bond agrees (cheap next to a frame)
      file.write_frame(*dyn);
      last_frame = s;
    }
    if (config.checkpoint_every > 0 && s % config.checkpoint_every == 0 && s > first_step && !final) {
      file.flush();
      Checkpoint c;
      c.state = dyn->gather_state();
      c.reference = start.position;
      c.series = series;
      c.frames = file.frames();
      c.fingerprint = print;
      std::optional<std::string> error;
      if (root) {
        try {
          write_checkpoint(checkpoint_name(output, static_cast<int>((s / config.checkpoint_every) % 2)), c);
        } catch (const InputError& e) {
          error = e.what();
        }
      }
      raise_if_any(comm, error);
    }
    times.output += MPI_Wtime() - t0;
    if (config.progress_every > 0 && s % config.progress_every == 0 && s > first_step && root) {
      const double elapsed = MPI_Wtime() - loop_start;
      const double rate = static_cast<double>(net.atom_count()) * static_cast<double>(s - first_step) / elapsed;
      const double eta_s = rate > 0 ? static_cast<double>(net.atom_count()) * static_cast<double>(config.steps - s) / rate : 0;
      fmt::print(stderr, "step {:>9}  t {:>10.2f}  broken {:>7}  tip x {:>9.2f}  {:.3g} atom-steps/s  ETA {:.0f} s\n", s,
                 dyn->time(), series.broken_bonds.empty() ? 0 : series.broken_bonds.back(),
                 series.tip_x.empty() ? 0.0 : series.tip_x.back(), rate, eta_s);
    }
  };
  // Driven start: before the forces of step n, the midline bonds whose reference x is behind the
  // front crack_length + drive_speed t_n are cut (a pure function of t_n and the geometry, so a
  // restart cuts the same ones; bonds already broken are skipped).
  std::size_t next_driven = 0;
  auto drive = [&] {
    if (config.drive_speed <= 0 || dyn->time() >= config.drive_length / config.drive_speed) return;
    const double front = crack_length + config.drive_speed * dyn->time();
    std::vector<std::int32_t> now;
    while (next_driven < driven.size() && driven[next_driven].first < front) now.push_back(driven[next_driven++].second);
    if (!now.empty()) dyn->force_break(now);
  };
  if (!restart) {
    drive();
    record(config.steps == 0);
  }
  while (dyn->step_count() < config.steps && !stop) {
    dyn->step();
    balancer.after_step(dyn);
    drive();
    record(dyn->step_count() == config.steps);
  }
  if (last_frame != dyn->step_count()) record(true);  // the tip stop: make sure the last frame is written
  dyn->verify_break_consistency();
  const double loop = MPI_Wtime() - loop_start;
  result.state = dyn->gather_state();
  BreakHistory history{net, break_times(result.state.break_step, config.dt), seed, config.dt};
  // The crack measurements go into the run file too when the run is measurable (the same on
  // every rank: a pure function of the gathered break times).
  std::optional<CrackReport> crack;
  try {
    CrackOptions options;
    options.a = model.a;
    options.eps = model.eps();
    crack = measure_crack(net, history.break_time, seed, dyn->time(), options);
    history.crack = &*crack;
  } catch (const InputError& e) {
    say(fmt::format("no crack measurements in the run file: {}\n", e.what()));
  }
  // R(t) of the conducting layer, a pure function of the break history (the layer only changes
  // when a bond breaks): solved after the loop on the same ranks, one solve per changed broken set.
  std::optional<ResistanceHistory> resistance;
  if (config.resistance_every > 0) {
    const double t0 = MPI_Wtime();
    std::vector<double> at;
    for (std::int64_t s = 0; s <= dyn->step_count(); s += config.resistance_every) at.push_back(static_cast<double>(s) * config.dt);
    resistance = resistance_history(comm, net, history.break_time, at);
    history.resistance = &*resistance;
    say(fmt::format("resistance of the layer ({} x {} grid): {} samples, {} solves, {:.3g} s; R/R0 at the end {:.4g}\n",
                    resistance->grid.nx, resistance->grid.ny, at.size(), resistance->solves, MPI_Wtime() - t0,
                    resistance->resistance.back() / resistance->intact_resistance));
  }
  file.finish(series, history);

  result.steps_run = dyn->step_count() - first_step;
  result.seconds = loop;
  result.atom_steps_per_s = loop > 0 ? static_cast<double>(net.atom_count()) * result.steps_run / loop : 0.0;
  times.forces = dyn->force_seconds();
  times.halo = dyn->halo_seconds();
  print_timing(times, loop, result.atom_steps_per_s, ranks, comm);
  if (balancer.moves() > 0) {
    const auto& atoms = balancer.partition().atoms;
    say(fmt::format("load balance: the cuts moved {} times ({:.3g} s, in Other); atoms per strip now {}..{}\n",
                    balancer.moves(), balancer.move_seconds(), *std::min_element(atoms.begin(), atoms.end()),
                    *std::max_element(atoms.begin(), atoms.end())));
  }
  if (result.arrested) say(fmt::format("stopped: the crack arrested (no bond broke for {:g})\n", config.arrest_time));
  if (result.tip_reached_end) say(fmt::format("stopped: the crack tip reached x = {:.2f} (limit {:.2f})\n", result.final.tip_x, stop_at));
  return result;
}

}  // namespace crnfrac
