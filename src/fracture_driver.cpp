// The fracture run as a short sequence of named steps: derive the scales, load the strip, restart
// or relax, decompose, run the loop (an observer records, writes frames and checkpoints and
// reports progress; a stop rule ends the run), then measure the crack and R(t).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>

#include "crnfrac/balance.hpp"
#include "crnfrac/cpu_time.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/fracture.hpp"
#include "crnfrac/griffith.hpp"
#include "crnfrac/holding.hpp"
#include "crnfrac/parallel.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/run_io.hpp"
#include "crnfrac/strip.hpp"
#include "crnfrac/window.hpp"

namespace crnfrac {

namespace {

void say(MPI_Comm comm, const std::string& text) {
  if (is_root(comm)) fmt::print(stderr, "{}", text);
}

// The lengths and speeds a run derives from its deck and sample.
struct RunScales {
  double W = 0, Lx = 0;                   // grip separation, strip length
  double delta = 0, delta_G = NAN, c_R = NAN, strain_yy = 0, c_R_strained = NAN;
  double crack_length = 0, tip_origin = 0, stop_at = 0;
  double dt_max = 0;                      // the stability estimate of the time step
  WindowGeometry window;                  // a moving window's (window_length > 0)
};

// The moving window's lengths from the deck (defaults: ahead Lx / 2, slab W / 4), refused unless
// a shift recycles only material behind the crack and the drive ends before the first shift.
WindowGeometry window_geometry(const FractureConfig& config, const RunScales& s, double margin) {
  WindowGeometry w;
  w.ahead = config.window_ahead < 0 ? 0.5 * s.Lx : config.window_ahead;
  w.slab = config.window_slab < 0 ? 0.25 * s.W : config.window_slab;
  if (config.window_length < s.Lx)
    throw InputError(fmt::format("window_length: {} must be >= the strip length {:.6g} (0: no window)", config.window_length, s.Lx));
  const double most = s.Lx - w.slab - s.W;
  if (!(w.ahead > margin && w.ahead <= most))
    throw InputError(fmt::format("window_ahead: {:.6g} must be in ({:.6g}, {:.6g}] (stop margin .. strip length minus "
                                 "window_slab minus W, so a shift recycles only cracked material)", w.ahead, margin, most));
  if (s.crack_length + config.drive_length >= s.Lx - w.ahead)
    throw InputError(fmt::format("window_ahead: {:.6g}: the seed and drive (to x = {:.6g}) must end before the first shift "
                                 "at x = {:.6g}", w.ahead, s.crack_length + config.drive_length, s.Lx - w.ahead));
  w.end = s.Lx + std::floor((config.window_length - s.Lx + w.slab) / w.slab) * w.slab;
  return w;
}

// The stability estimate of the time step; a larger dt is refused unless force_dt is set.
double check_time_step(const FractureConfig& config, MPI_Comm comm) {
  const double dt_max = stable_dt(config.model, config.eta);
  if (config.dt > dt_max) {
    const std::string what = fmt::format("dt: {} exceeds the stability estimate {:.4g} of semi-implicit Euler at eta = {} "
                                         "(docs/model.md, Time integration)", config.dt, dt_max, config.eta);
    if (!config.force_dt) throw InputError(what + "; set force_dt = true to run anyway");
    say(comm, "warning: " + what + "\n");
  }
  return dt_max;
}

// c_R and Delta_G from the moduli (the Griffith strip relaxation runs on rank 0), then Delta and
// the crack geometry. Free ends: one tip running right from the seed at the left end. Periodic x:
// the seed has a second tip running left (and wrapping); x is measured from the point opposite the
// seed's centre, so the right tip is the furthest broken bond and the tips meet at that point.
RunScales derive_scales(const FractureConfig& config, const Network& net,
                        const std::optional<ElasticConstants>& moduli, MPI_Comm comm) {
  RunScales s;
  s.dt_max = check_time_step(config, comm);
  const auto [bottom, top] = grip_levels(net, config.sample);
  s.W = top - bottom;
  s.Lx = net.box.length.x;
  if (!net.box.periodic[0]) throw InputError(config.sample + ": fracture strips must be periodic in x");
  if (net.box.periodic[1]) throw InputError(config.sample + ": the sample is periodic in y: fracture needs a gripped strip");
  if (moduli) {
    ElasticConstants m = *moduli;
    complete_wave_speeds(m);
    s.c_R = m.c_R;
    compute_on_root(comm, {&s.delta_G, 1}, [&] { s.delta_G = compute_griffith(net, config.model, m).delta_G; });
  }
  if (config.delta_ratio && !std::isfinite(s.delta_G))
    throw InputError(config.sample + ": delta_ratio needs Delta_G, but the sample has no moduli (not a honeycomb and no "
                     "/parameters B and mu): give delta instead");
  s.delta = config.delta ? *config.delta : *config.delta_ratio * s.delta_G;
  s.strain_yy = s.delta / s.W;
  s.crack_length = config.crack_length < 0 ? s.W : config.crack_length;
  const double margin = config.stop_margin < 0 ? 0.25 * s.W : config.stop_margin;
  s.tip_origin = config.periodic_x ? 0.5 * s.crack_length - 0.5 * s.Lx : 0.0;
  s.stop_at = s.tip_origin + s.Lx - margin;
  if (config.window_length > 0) {
    s.window = window_geometry(config, s, margin);
    s.stop_at = s.window.end - s.window.slab - margin;  // (the last slab is the held buffer)
  }
  return s;
}

// Surface-wave speed of `torus` strained by diag(1, 1 + strain_yy), measured on rank 0 and
// broadcast; NaN without a torus, or (with a warning) if a relaxation fails to converge. A strain
// the lattice cannot support (no surface wave, lost ellipticity) is refused as an input error.
double strained_rayleigh_speed(const std::optional<Network>& torus, const Model& model, double strain_yy, MPI_Comm comm) {
  double c = NAN;
  if (!torus) return c;
  compute_on_root(comm, {&c, 1}, [&] {
    try {
      c = surface_wave(measure_incremental_moduli(*torus, model, {1.0, 0.0, 1.0 + strain_yy})).c_R;
    } catch (const InputError& e) {
      throw InputError(fmt::format("c_R_strained at strain_yy = {:.4g}: {}", strain_yy, e.what()));
    } catch (const std::runtime_error& e) {
      fmt::print(stderr, "warning: c_R_strained unknown: {}\n", e.what());
    }
  });
  return c;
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

// The strip at t = 0 before any relaxation: affinely strained, with its seed crack.
struct LoadedStrip {
  std::vector<Angle> angles;
  std::vector<std::uint8_t> grips, seed;
  Network start;                                           // the t = 0 positions
  std::vector<std::pair<double, std::int32_t>> driven;     // the bonds a driven start cuts, by x
  std::int64_t seeded = 0;                                 // bonds cut by the seed
  std::vector<std::uint8_t> open;                          // a moving window's seam bonds at x = 0 (else empty)
};

// `windowed`: `net` is wrapped_into_box(sample), whose seam bonds are open, neither seed nor driven.
LoadedStrip load_strip(const FractureConfig& config, const Network& net, const RunScales& s, bool windowed = false) {
  LoadedStrip strip{derive_angles(net), grip_mask(net), {}, net, {}, 0, {}};
  apply_affine_strain(strip.start, s.delta);
  strip.seed = seed_crack(strip.start, s.crack_length);
  std::vector<std::uint8_t> skip = strip.seed;
  if (windowed) {
    strip.open = seam_bonds(net);
    for (std::size_t b = 0; b < skip.size(); ++b) strip.seed[b] &= !strip.open[b], skip[b] |= strip.open[b];
  }
  if (config.drive_speed > 0) strip.driven = driven_bonds(strip.start, skip, s.crack_length + config.drive_length);
  for (auto b : strip.seed) strip.seeded += b;
  return strip;
}

// The uniformly strained strip without its seed must keep every bond: relaxed, and affine too when
// the run starts unrelaxed (rank 0 relaxes it; every rank throws the same refusal, which names the
// sample's holding limit).
void refuse_unless_holding(const FractureConfig& config, const Network& net, const LoadedStrip& strip, const RunScales& s,
                           MPI_Comm comm) {
  std::optional<std::string> refusal;
  if (is_root(comm))
    refusal = holding_refusal(check_holding(net, strip.angles, config.model, s.delta, config.relax_tolerance,
                                            static_cast<int>(config.relax_steps), !config.relax), s.delta_G);
  raise_if_any(comm, refusal);
}

// "eta 2 (checkpoint) vs 1.5 (now), ..." for two fingerprints of "key=value" words.
std::string fingerprint_differences(const std::string& then, const std::string& now) {
  auto words = [](const std::string& text) {
    std::map<std::string, std::string> out;
    std::istringstream in(text);
    for (std::string word; in >> word;) {
      const auto eq = word.find('=');
      out[word.substr(0, eq)] = eq == std::string::npos ? "" : word.substr(eq + 1);
    }
    return out;
  };
  const auto a = words(then), b = words(now);
  std::string list;
  for (const auto& [key, value] : b) {
    const auto old = a.find(key);
    const std::string was = old == a.end() ? "unset" : old->second;
    if (was == value) continue;
    list += fmt::format("{}{} {} (checkpoint) vs {} (now){}", list.empty() ? "" : ", ", key, was, value,
                        key == "sample_content" ? ": the sample is not the one the run started from" : "");
  }
  return list.empty() ? "a checkpoint of an older crnfrac" : list;
}

// The newer checkpoint of `output`, refused unless it is of this run's physics and sample.
Checkpoint matching_checkpoint(const std::string& output, const std::string& fingerprint, const Network& net) {
  Checkpoint resume = read_latest_checkpoint(output);
  if (resume.fingerprint != fingerprint)
    throw InputError(fmt::format("{}: --restart with different physics than the checkpointed run: {}", output,
                                 fingerprint_differences(resume.fingerprint, fingerprint)));
  if (resume.reference.size() != net.atom_count() || resume.state.broken.size() != net.bond_count())
    throw InputError(output + ": the checkpoint does not match the sample's size");
  return resume;
}

// Static relaxation of `start` with the bonds `cut` (empty: none) on rank 0 (grips frozen),
// broadcast to every rank. Breaking is off: bonds past eps keep their linear force (evaluate()
// would drop it and let the seed unzip statically); they break at the first step of the run instead.
void relax_on_root(const FractureConfig& config, Network& start, const LoadedStrip& strip, std::span<const std::uint8_t> frozen,
                   std::span<const std::uint8_t> cut, const std::string& what, MPI_Comm comm) {
  std::vector<double> xy(2 * start.atom_count());
  compute_on_root(comm, xy, [&] {
    RelaxOptions options;
    options.force_tolerance = config.relax_tolerance;
    options.max_steps = static_cast<int>(config.relax_steps);
    options.frozen = frozen;
    options.broken = cut;
    Model unbreakable = config.model;
    unbreakable.break_ratio = 1e6;
    const RelaxResult r = relax(start, strip.angles, unbreakable, options);
    fmt::print(stderr, "relaxed the strained{}: {} steps, max force {:.3g}{}\n", what, r.steps, r.max_force,
               r.converged ? "" : " (not converged: continuing)");
    for (std::size_t i = 0; i < start.atom_count(); ++i) {
      xy[2 * i] = start.position[i].x;
      xy[2 * i + 1] = start.position[i].y;
    }
  });
  for (std::size_t i = 0; i < start.atom_count(); ++i) start.position[i] = {xy[2 * i], xy[2 * i + 1]};
}

// The run's start: relaxed with the seed cut, or uniform (the seed is cut after: the MD opens it);
// a moving window's seam is open either way. `frozen`: the grips (and a window's buffer).
void relax_start(const FractureConfig& config, LoadedStrip& strip, std::span<const std::uint8_t> frozen, MPI_Comm comm) {
  std::vector<std::uint8_t> cut = config.relax_seeded ? strip.seed : std::vector<std::uint8_t>{};
  if (!strip.open.empty()) {
    if (cut.empty()) cut.assign(strip.open.size(), 0);
    for (std::size_t b = 0; b < cut.size(); ++b) cut[b] |= strip.open[b];
  }
  relax_on_root(config, strip.start, strip, frozen, cut,
                config.relax_seeded ? ", seeded strip" : " uniform strip (the seed is cut after it)", comm);
}

// What a moving window recycles material into: the uniformly strained strip without a seam,
// relaxed when the run relaxes its start (from `affine`, the t = 0 positions before relaxation).
std::vector<Vec2> window_fresh_state(const FractureConfig& config, const LoadedStrip& strip, Network affine, MPI_Comm comm) {
  if (config.relax) relax_on_root(config, affine, strip, strip.grips, {}, " periodic strip without a seam (the window's fresh material)", comm);
  return affine.position;
}

DynamicsParams dynamics_params(const FractureConfig& config, const RunScales& s) {
  DynamicsParams params;
  params.kernel.model = config.model;
  params.kernel.eta = config.eta;
  params.kernel.damp_angles = config.damp_angles;
  params.kernel.breaking = config.breaking;
  params.dt = config.dt;
  params.tip_origin = s.tip_origin;
  return params;
}

void report_setup(const Dynamics& dyn, const StripPartition& partition, const Network& net, const LoadedStrip& strip,
                  const RunScales& s, const FractureConfig& config, bool have_torus, MPI_Comm comm) {
  const int ranks = mpi_size(comm);
  const std::int64_t mine[2] = {dyn.domain().owned, dyn.domain().ghosts()};
  std::vector<std::int64_t> all(2 * ranks);
  MPI_Gather(mine, 2, MPI_INT64_T, all.data(), 2, MPI_INT64_T, 0, comm);
  std::string table;
  for (int r = 0; r < ranks; ++r) table += fmt::format(" {}:{}+{}", r, all[2 * r], all[2 * r + 1]);
  say(comm, fmt::format("{} atoms, {} bonds in {} strips (METIS on {} columns): edge cut {} bonds, imbalance {:.2f}%\n"
                        "  owned+ghost atoms per rank:{}\n", net.atom_count(), net.bond_count(), ranks, partition.columns,
                        partition.edge_cut, 100 * partition.imbalance, table));
  say(comm, fmt::format("Delta = {:.6g} (Delta_G = {:.6g}, ratio {:.4g}), W = {:.6g}, seed crack {:.4g} ({} bonds), c_R = {:.5g}, "
                        "dt = {} (limit {:.3g})\n", s.delta, s.delta_G, s.delta / s.delta_G, s.W, s.crack_length,
                        strip.seeded, s.c_R, config.dt, s.dt_max));
  if (std::isfinite(s.c_R_strained))
    say(comm, fmt::format("uniformly strained strip (strain_yy = {:.4g}): c_R_strained = {:.5g}{}\n", s.strain_yy,
                          s.c_R_strained, std::isfinite(s.c_R) ? fmt::format(" ({:.4f} c_R)", s.c_R_strained / s.c_R) : ""));
  else if (!have_torus)
    say(comm, "c_R_strained unknown: no torus for the strained strip (set 'torus' in the deck)\n");
}

// The run file's /parameters: the deck's keys and what the run derived from them.
Parameters run_parameters(const FractureConfig& config, const RunScales& s, const StripPartition& partition, int ranks) {
  Parameters p = to_parameters(config);
  p["delta_resolved"] = s.delta;
  p["delta_G"] = s.delta_G;
  p["c_R"] = s.c_R;
  p["strain_yy"] = s.strain_yy;
  p["c_R_strained"] = s.c_R_strained;
  p["grip_separation"] = s.W;
  p["crack_length_resolved"] = s.crack_length;
  p["dt_stability_estimate"] = s.dt_max;
  p["ranks"] = std::int64_t{ranks};
  p["edge_cut"] = partition.edge_cut;
  return p;
}

// Driven start: before the forces of step n, the midline bonds whose reference x is behind the
// front crack_length + drive_speed t_n are cut (a pure function of t_n and the geometry, so a
// restart cuts the same ones; bonds already broken are skipped).
class DrivenStart {
public:
  DrivenStart(const FractureConfig& config, const RunScales& s, const std::vector<std::pair<double, std::int32_t>>& bonds)
      : speed_(config.drive_speed), length_(config.drive_length), crack_length_(s.crack_length), bonds_(bonds) {}
  void apply(Dynamics& dyn) {
    if (speed_ <= 0 || dyn.time() >= length_ / speed_) return;
    const double front = crack_length_ + speed_ * dyn.time();
    std::vector<std::int32_t> now;
    while (next_ < bonds_.size() && bonds_[next_].first < front) now.push_back(bonds_[next_++].second);
    if (!now.empty()) dyn.force_break(now);
  }

private:
  double speed_, length_, crack_length_;
  const std::vector<std::pair<double, std::int32_t>>& bonds_;
  std::size_t next_ = 0;
};

// When a run stops early: the tip reached the end of the strip, or no bond broke for arrest_time
// after the drive (counted from the last observed change, also on restart).
class StopRule {
public:
  StopRule(const FractureConfig& config, const RunScales& s, const ObservableSeries& series)
      : stop_at_(s.stop_at), arrest_time_(config.arrest_time),
        drive_end_(config.drive_speed > 0 ? config.drive_length / config.drive_speed : 0.0),
        last_broken_(series.broken_bonds.empty() ? -1 : series.broken_bonds.back()) {
    for (std::size_t k = series.size(); k-- > 1;)
      if (series.broken_bonds[k] != series.broken_bonds[k - 1]) { last_break_time_ = series.time[k]; break; }
  }
  // Updates `result`'s stop flags from the newest observation; true: stop.
  bool update(const Observables& o, FractureResult& result) {
    if (o.tip_x >= stop_at_) result.tip_reached_end = true;
    if (o.broken_bonds != last_broken_) last_broken_ = o.broken_bonds, last_break_time_ = o.time;
    if (arrest_time_ > 0 && o.time >= drive_end_ + arrest_time_ && o.time - last_break_time_ >= arrest_time_)
      result.arrested = true;
    return result.tip_reached_end || result.arrested;
  }
  double stop_at() const { return stop_at_; }

private:
  double stop_at_, arrest_time_, drive_end_;
  std::int64_t last_broken_;
  double last_break_time_ = 0.0;
};

// What happens between steps: observables every observe_every steps (and the stop rule on them),
// frames every snapshot_every, checkpoints every checkpoint_every, progress every progress_every.
class RunObserver {
public:
  RunObserver(const FractureConfig& config, StopRule& stop, RunFile& file, ObservableSeries& series,
              FractureResult& result, Checkpoint base, const std::string& output, std::int64_t first_step,
              std::size_t atoms, const MovingWindow* window, MPI_Comm comm)
      : config_(config), stop_(stop), file_(file), series_(series), result_(result), base_(std::move(base)),
        output_(output), window_(window), comm_(comm), first_step_(first_step), atoms_(atoms),
        last_observed_(series.step.empty() ? -1 : series.step.back()), last_frame_(file.last_frame_step()),
        loop_start_(MPI_Wtime()) {}

  // At step s (final: the last step of the run). True: stop the run.
  bool record(Dynamics& dyn, bool final) {
    const std::int64_t s = dyn.step_count();
    bool stop = false;
    if ((s % config_.observe_every == 0 || final) && s != last_observed_) stop = observe(dyn);
    const double t0 = MPI_Wtime();  // output time: frames and checkpoints (observing is compute)
    if (((config_.snapshot_every > 0 && s % config_.snapshot_every == 0) || s == 0 || final) && s != last_frame_)
      write_frame(dyn);
    if (config_.checkpoint_every > 0 && s % config_.checkpoint_every == 0 && s > first_step_ && !final)
      write_checkpoint_now(dyn, s);
    output_seconds_ += MPI_Wtime() - t0;
    if (config_.progress_every > 0 && s % config_.progress_every == 0 && s > first_step_) progress(dyn, s);
    return stop;
  }
  std::int64_t last_frame() const { return last_frame_; }
  double output_seconds() const { return output_seconds_; }
  double loop_start() const { return loop_start_; }

private:
  bool observe(Dynamics& dyn) {
    const Observables o = window_ ? window_->observe(dyn) : dyn.observe();
    series_.add(o);
    last_observed_ = o.step;
    result_.final = o;
    return stop_.update(o, result_);
  }
  void write_frame(Dynamics& dyn) {
    dyn.verify_break_consistency();  // every copy of every bond agrees (cheap next to a frame)
    file_.write_frame(dyn);
    last_frame_ = dyn.step_count();
  }
  void write_checkpoint_now(const Dynamics& dyn, std::int64_t s) {
    file_.flush();
    Checkpoint c = base_;
    c.state = dyn.gather_state();
    c.series = series_;
    c.frames = file_.frames();
    if (window_) c.window = window_->state();
    compute_on_root(comm_, {}, [&] {
      write_checkpoint(checkpoint_name(output_, static_cast<int>((s / config_.checkpoint_every) % 2)), c);
    });
  }
  void progress(const Dynamics& dyn, std::int64_t s) const {
    const double elapsed = MPI_Wtime() - loop_start_;
    const double rate = static_cast<double>(atoms_) * static_cast<double>(s - first_step_) / elapsed;
    const double eta_s = rate > 0 ? static_cast<double>(atoms_) * static_cast<double>(config_.steps - s) / rate : 0;
    say(comm_, fmt::format("step {:>9}  t {:>10.2f}  broken {:>7}  tip x {:>9.2f}  {:.3g} atom-steps/s  ETA {:.0f} s\n", s,
                           dyn.time(), series_.broken_bonds.empty() ? 0 : series_.broken_bonds.back(),
                           series_.tip_x.empty() ? 0.0 : series_.tip_x.back(), rate, eta_s));
  }

  const FractureConfig& config_;
  StopRule& stop_;
  RunFile& file_;
  ObservableSeries& series_;
  FractureResult& result_;
  Checkpoint base_;  // what every checkpoint shares: the reference positions and the fingerprint
  const std::string& output_;
  const MovingWindow* window_;  // or none
  MPI_Comm comm_;
  std::int64_t first_step_;
  std::size_t atoms_;
  std::int64_t last_observed_, last_frame_;
  double loop_start_, output_seconds_ = 0.0;
};

// The crack measurements and R(t) of the conducting layer: pure functions of the gathered break
// times, the same on every rank (R is solved on all ranks, one solve per changed broken set).
struct RunAnalysis {
  std::optional<CrackReport> crack;
  std::optional<ResistanceHistory> resistance;
};

RunAnalysis analyse_breaks(const FractureConfig& config, const Network& net, const std::vector<double>& break_time,
                           const std::vector<std::uint8_t>& seed, std::int64_t steps, MPI_Comm comm) {
  RunAnalysis out;
  try {
    CrackOptions options;
    options.a = config.model.a;
    options.eps = config.model.eps();
    out.crack = measure_crack(net, break_time, seed, static_cast<double>(steps) * config.dt, options);
  } catch (const InputError& e) {
    say(comm, fmt::format("no crack measurements in the run file: {}\n", e.what()));
  }
  if (config.resistance_every > 0) {
    const double t0 = MPI_Wtime();
    std::vector<double> at;
    for (std::int64_t s = 0; s <= steps; s += config.resistance_every) at.push_back(static_cast<double>(s) * config.dt);
    out.resistance = resistance_history(comm, net, break_time, at);
    say(comm, fmt::format("resistance of the layer ({} x {} grid): {} samples, {} solves, {:.3g} s; R/R0 at the end {:.4g}\n",
                          out.resistance->grid.nx, out.resistance->grid.ny, at.size(), out.resistance->solves,
                          MPI_Wtime() - t0, out.resistance->resistance.back() / out.resistance->intact_resistance));
  }
  return out;
}

void print_timing(double forces, double halo, double output, double total, double atom_steps_per_s, MPI_Comm comm) {
  const int ranks = mpi_size(comm);
  const double mine[4] = {forces, halo, output, total - forces - halo - output};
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

void report_end(const FractureResult& result, const StripBalancer& balancer, const StopRule& stop,
                const FractureConfig& config, MPI_Comm comm) {
  if (balancer.moves() > 0) {
    const auto& atoms = balancer.partition().atoms;
    say(comm, fmt::format("load balance: the cuts moved {} times ({:.3g} s, in Other); atoms per strip now {}..{}\n",
                          balancer.moves(), balancer.move_seconds(), *std::min_element(atoms.begin(), atoms.end()),
                          *std::max_element(atoms.begin(), atoms.end())));
  }
  if (result.arrested) say(comm, fmt::format("stopped: the crack arrested (no bond broke for {:g})\n", config.arrest_time));
  if (result.tip_reached_end)
    say(comm, fmt::format("stopped: the crack tip reached x = {:.2f} (limit {:.2f})\n", result.final.tip_x, stop.stop_at()));
}

}  // namespace

FractureResult run_fracture(const FractureConfig& config, const Sample& sample,
                            const std::optional<ElasticConstants>& moduli, const std::string& output, bool restart,
                            MPI_Comm comm, const std::optional<Network>& torus) {
  validate(config);
  const int ranks = mpi_size(comm);
  RunScales scales = derive_scales(config, sample.network, moduli, comm);
  const bool windowed = config.window_length > 0;
  const Network net = windowed ? wrapped_into_box(sample.network) : config.periodic_x ? sample.network : open_ends(sample.network);
  const std::string fingerprint = physics_fingerprint(config, scales.delta, sample.network);
  LoadedStrip strip = load_strip(config, net, scales, windowed);
  if (!restart && windowed) {  // the window's start has free ends, as the fixed strip
    const Network fixed = open_ends(sample.network);
    refuse_unless_holding(config, fixed, load_strip(config, fixed, scales), scales, comm);
  } else if (!restart) {
    refuse_unless_holding(config, net, strip, scales, comm);
  }
  scales.c_R_strained = strained_rayleigh_speed(torus, config.model, scales.strain_yy, comm);

  std::optional<MovingWindow> window;
  Checkpoint resume;
  if (restart) resume = matching_checkpoint(output, fingerprint, net);
  if (windowed) {  // its buffer starts in the fresh state
    window.emplace(net, window_fresh_state(config, strip, strip.start, comm), scales.window, resume.window);
    for (std::size_t i = 0; i < net.atom_count(); ++i)
      if (window->frozen()[i]) strip.start.position[i] = window->reference().position[i];
  }
  const std::span<const std::uint8_t> frozen = window ? window->frozen() : std::span<const std::uint8_t>(strip.grips);
  if (restart) {
    if (config.steps < resume.state.step)
      throw InputError(fmt::format("{}: --restart with steps = {}, but the checkpoint is at step {}: give steps >= {}",
                                   output, config.steps, resume.state.step, resume.state.step));
    strip.start.position = resume.reference;
  } else if (config.relax) {
    relax_start(config, strip, frozen, comm);
  }
  if (window) window->set_start(strip.start.position);

  const Network& dynamics_net = window ? window->reference() : strip.start;  // (updated in place by the shifts)
  DynamicsParams params = dynamics_params(config, scales);
  std::vector<std::uint8_t> broken = strip.seed;
  if (window) {
    params.tip_origin = window->tip_origin();
    const auto open = window->open_bonds();
    for (std::size_t b = 0; b < broken.size(); ++b) broken[b] |= open[b];
  }
  const StripPartition partition = partition_strips(dynamics_net, ranks, comm);
  auto dyn = std::make_unique<Dynamics>(dynamics_net, strip.angles, partition, params, frozen, std::span<const Vec2>{}, broken,
                                        comm);
  StripBalancer balancer(dynamics_net, strip.angles, frozen, partition, {config.balance_every, config.balance_threshold},
                         comm);
  report_setup(*dyn, partition, net, strip, scales, config, torus.has_value(), comm);

  ObservableSeries series;
  if (restart) {
    dyn->restore(resume.state);
    series = resume.series;
  }
  FrameOptions frame_options = config.frames;
  frame_options.model = config.model;  // the stress and kinetic-energy fields use the run's model
  RunFile file(output, comm, net, run_parameters(config, scales, partition, ranks), restart, restart ? resume.frames : 0,
               frame_options);

  FractureResult result;
  StopRule stop(config, scales, series);
  Checkpoint base;
  base.reference = strip.start.position;
  base.fingerprint = fingerprint;
  const std::int64_t first_step = dyn->step_count();
  const double loop_cpu_start = process_cpu_seconds();
  RunObserver observer(config, stop, file, series, result, std::move(base), output, first_step, net.atom_count(),
                       window ? &*window : nullptr, comm);
  DrivenStart drive(config, scales, strip.driven);
  bool stopped = false;
  if (!restart) {
    drive.apply(*dyn);
    stopped = observer.record(*dyn, config.steps == 0);
  }
  while (dyn->step_count() < config.steps && !stopped) {
    dyn->step();
    balancer.after_step(dyn);
    drive.apply(*dyn);
    if (window && dyn->step_count() % config.observe_every == 0)
      window->apply(dyn, strip.angles, balancer.partition(), params, comm);
    stopped = observer.record(*dyn, dyn->step_count() == config.steps);
  }
  if (observer.last_frame() != dyn->step_count()) observer.record(*dyn, true);  // the tip stop: write the last frame
  dyn->verify_break_consistency();
  const double loop = MPI_Wtime() - observer.loop_start();
  double loop_cpu = process_cpu_seconds() - loop_cpu_start;
  MPI_Allreduce(MPI_IN_PLACE, &loop_cpu, 1, MPI_DOUBLE, MPI_MAX, comm);

  result.state = dyn->gather_state();
  const std::vector<double> break_time = break_times(result.state.break_step, config.dt);
  std::optional<UnrolledHistory> history;  // a window run's crack history as one fixed strip
  if (window) history = window->unrolled(result.state, strip.seed, config.dt);
  const RunAnalysis analysis = history ? analyse_breaks(config, history->reference, history->break_time, history->seed,
                                                        dyn->step_count(), comm)
                                       : analyse_breaks(config, net, break_time, strip.seed, dyn->step_count(), comm);
  file.finish(series, {net, break_time, strip.seed, config.dt, analysis.crack ? &*analysis.crack : nullptr,
                       analysis.resistance ? &*analysis.resistance : nullptr, history ? &*history : nullptr});

  result.delta = scales.delta;
  result.delta_G = scales.delta_G;
  result.c_R = scales.c_R;
  result.strain_yy = scales.strain_yy;
  result.c_R_strained = scales.c_R_strained;
  result.steps_run = dyn->step_count() - first_step;
  if (window) result.window_shifts = window->state().shifts;
  result.seconds = loop;
  result.cpu_seconds = loop_cpu;
  result.resistance = analysis.resistance;
  result.atom_steps_per_s = loop > 0 ? static_cast<double>(net.atom_count()) * result.steps_run / loop : 0.0;
  print_timing(dyn->force_seconds(), dyn->halo_seconds(), observer.output_seconds(), loop, result.atom_steps_per_s, comm);
  report_end(result, balancer, stop, config, comm);
  return result;
}

}  // namespace crnfrac
