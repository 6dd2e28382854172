#pragma once
// Crack measurements (docs/model.md, Crack measurements), computed from when each bond broke: the main-crack
// tip x_tip(t) (the front of the path of broken bonds from the seed to the furthest one connected
// to it, across single intact bonds where needed), its steady velocity, the
// fracture-surface length L(t) = eps * (bonds broken since t = 0) and its smoothed rate, and the
// branches off the main crack path. Everything is in reference (unstrained) coordinates.
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "crnfrac/network.hpp"

namespace crnfrac {

inline constexpr double kIntact = std::numeric_limits<double>::infinity();

struct CrackOptions {
  double off_midline_distance = 4;  // a broken bond further than this from y_mid is off the midline (a)
  double transient_length = -1;     // tip advance left out at the start of the fit; < 0: W
  double end_margin = -1;           // tip positions this close to the end are left out; < 0: W/4
  double smoothing_time = -1;       // window of the dL/dt regression; < 0: time to advance 5 a at v (arrested: t_end / 20)
  double arrest_fraction = 0.25;    // short of the end zone and no tip advance in this last fraction of the run: arrested
  double arrest_time = 0;           // > 0: also arrested after no tip advance for this long (the run's stop rule)
  double a = 4.0;                   // bond length, the unit of the default smoothing
  double eps = 5.0;                 // breaking length: L = eps * broken bonds
};

struct TipPoint {
  double t, x, y;
};

struct Branch {
  int bonds = 0;
  double x_min = 0, x_max = 0;  // extent along the crack direction
  double length = 0;            // eps * bonds
  bool reaches_end = false;     // a macro-branch: into the end zone, over at least end_margin in x
};

enum class CrackOutcome { arrested, through, branched };
std::string to_string(CrackOutcome o);

struct CrackReport {
  double W = 0, y_mid = 0, x_seed_tip = 0, x_end = 0;
  std::vector<TipPoint> tip;  // one point each time the main-crack tip moves forward
  // Steady window and linear fit of x_tip(t) over it.
  double window_t0 = 0, window_t1 = 0, window_x0 = 0, window_x1 = 0;
  int window_points = 0;
  double v = 0, v_err = 0;  // 0 for an arrested crack
  // The longest interval between two advances of the tip in the window (a temporary arrest lowers
  // the fitted v without stopping the crack): it starts at pause_t0 with the tip at pause_x.
  double pause_t0 = 0, pause_duration = 0, pause_x = 0;
  bool v_from_damage_front = false;  // the main tip had fewer than 5 points in the window
  double tip_x_final = 0, t_last_advance = 0;  // where and when the main-crack tip last moved forward
  // L(t) and smoothed dL/dt on a uniform grid of step dt_grid.
  double dt_grid = 0, smoothing_time = 0;  // dL/dt: linear regression of L over a moving window of smoothing_time
  std::vector<double> time, length, length_rate;
  double length_rate_mean = 0, length_rate_rms = 0;  // over the steady window
  double tip_rate_rms = 0;  // RMS deviation of the main tip's velocity, smoothed as dL/dt, over the steady window
  int broken_total = 0, broken_off_midline = 0, main_path_bonds = 0;
  std::vector<Branch> branches;  // off the main path, longest first
  CrackOutcome outcome = CrackOutcome::arrested;
};

// `break_time` has one entry per bond: the time it broke, kIntact if it never did; `seed` flags
// the bonds cut to seed the crack (their break time is ignored); t_end is when the run ended.
// Outcome: `branched` if a branch off the main path reaches the end zone (the last end_margin of
// the sample), else `through` if the main tip does (or any broken bond ahead of it: the run's stop
// rule), else `arrested`. A crack is arrested (v = 0,
// the dL/dt statistics over [0, t_last_advance]) if its tip stays short of the end zone and has
// not advanced in the last arrest_fraction * t_end of the run. Throws InputError if there is no
// seed, if the steady window is empty (the sample is shorter than the transient plus the end
// zone), if it holds fewer than 5 points of a crack that ran through (too short for the
// transient; where the main tip jumped across the window, v is fitted to the damage front, the
// furthest broken bond), or if the crack was still advancing when the run ended short of the end zone.
CrackReport measure_crack(const Network& reference, std::span<const double> break_time,
                          std::span<const std::uint8_t> seed, double t_end, const CrackOptions& options);

// Rate of a uniformly sampled series by a moving linear regression over `window` (a time; at
// least one sample either side), with its mean and RMS deviation over the samples in [t0, t1].
struct SmoothedRate {
  std::vector<double> rate;
  double mean = 0, rms = 0;
  int samples = 0;  // in [t0, t1]
};
SmoothedRate smoothed_rate(std::span<const double> time, std::span<const double> value, double window, double t0, double t1);

// The conducting layer during the run (docs/model.md, The resistor grid): from R(t) (uniform samples) the
// conductance crack length l_R(t) = width (1 - R0 / R(t)), the crack length that a straight cut
// from one end of a layer of this width would need to give the conductance 1/R (0 while intact,
// the width once the layer is cut through), its rate smoothed as dL/dt, and that rate's mean and
// RMS deviation over the crack's steady window. InputError for fewer than 2 samples.
struct ResistanceReport {
  double final_relative = 0;          // R / R0 at the end (+inf: cut through)
  double rate_mean = 0, rate_rms = 0;  // of dl_R/dt over the steady window (a velocity)
  int samples = 0;
};
ResistanceReport measure_resistance(std::span<const double> time, std::span<const double> resistance,
                                    double intact_resistance, double width, const CrackReport& crack);

// Least-squares line through (x, y): slope, its standard error, intercept.
struct LineFit {
  double slope = 0, slope_err = 0, intercept = 0;
};
LineFit fit_line(std::span<const double> x, std::span<const double> y);

}  // namespace crnfrac
