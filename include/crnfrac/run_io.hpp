#pragma once
// Output of a fracture run: one H5MD 1.1 run file written collectively with parallel HDF5 (MPI-IO
// driver, collective transfers; every rank writes the rows of the atoms it owns and the bonds it
// counts), an XDMF companion for ParaView, and the restart checkpoints. The run file lives under
// <path>.partial until the run ends, so a killed run never leaves a complete-looking file.
// Layout: docs/file-format.md.
#include <hdf5.h>
#include <mpi.h>

#include <array>
#include <string>
#include <vector>

#include "crnfrac/crack.hpp"
#include "crnfrac/integrator.hpp"
#include "crnfrac/resistance.hpp"
#include "crnfrac/sample_io.hpp"
#include "crnfrac/window.hpp"

namespace crnfrac {

// The observables sampled during the run, the same on every rank.
struct ObservableSeries {
  std::vector<std::int64_t> step, broken_bonds;
  std::vector<double> time, kinetic, potential, dissipated, removed_at_breaks, total, tip_x;
  void add(const Observables& o);
  std::size_t size() const { return step.size(); }
  void truncate(std::size_t n);
};

// When each bond broke, written at the end of a run: /connectivity/break_time (float64 [M], the
// time of the step whose break check broke the bond, +inf if intact; 0 for the seed),
// /connectivity/seed (int8 [M], 1 = cut to seed the crack) and the unstrained strip the bond
// indices and crack measurements refer to, /particles/reference/{position,grip,box}.
// With a crack measurement (measure_crack of this history; absent if the run is not measurable)
// also /observables/{main_crack_tip_x, main_crack_tip_y} (at each tip advance),
// {fracture_length, fracture_length_rate} (uniform grid; the rate's smoothing_time attribute).
struct BreakHistory {
  const Network& reference;
  std::vector<double> break_time;
  std::vector<std::uint8_t> seed;
  double dt = 0;                       // to give the measured series their steps
  const CrackReport* crack = nullptr;
  // R(t) of the conducting layer (resistance_history), written as /observables/resistance with
  // attributes intact_resistance and the grid (grid_nx, grid_ny, grid_spacing).
  const ResistanceHistory* resistance = nullptr;
  // A moving-window run: its history as one fixed strip, written as /window/{reference, bonds,
  // break_time, seed}, which the crack measurements of the file read (docs/window.md).
  const UnrolledHistory* window = nullptr;
};
// Break times from break steps (-1: intact -> +inf).
std::vector<double> break_times(const std::vector<std::int64_t>& break_step, double dt);

// Optional per-atom fields of the frames, each a time-dependent element /particles/network/<name>.
enum class FrameField { velocity, stress, kinetic_energy };
const std::vector<std::string>& frame_field_names();  // in FrameField order: "velocity", "stress", "kinetic_energy"

// How the frames are stored (deck keys frame_fields, frame_compression, frame_precision).
struct FrameOptions {
  std::vector<FrameField> fields;
  int compression = 0;            // deflate level of the frame chunks, 0 (none) .. 9
  bool double_precision = false;  // positions and fields as float64 instead of float32
  Model model;                    // for the stress and the kinetic energy
};

class RunFile {
public:
  // Collective. Creates <path>.partial, or (restart) reopens it (or a finished <path>) and drops
  // frames past `frames`; a restart keeps the fields and precision of the file and refuses other
  // fields. Throws InputError if it cannot.
  RunFile(const std::string& path, MPI_Comm comm, const Network& net, const Parameters& parameters, bool restart,
          hsize_t frames, const FrameOptions& options = {});
  ~RunFile();
  RunFile(const RunFile&) = delete;
  RunFile& operator=(const RunFile&) = delete;

  void write_frame(const Dynamics& dynamics);  // collective: positions, broken flags, the fields
  void flush();                                // collective: make the frames so far durable
  hsize_t frames() const { return frames_; }
  std::int64_t last_frame_step() const { return frame_step_.empty() ? -1 : frame_step_.back(); }
  // Collective: writes the observables and the break history, closes, renames to `path`; rank 0
  // writes <stem>.xmf.
  void finish(const ObservableSeries& series, const BreakHistory& breaks);
  static std::string partial_name(const std::string& path) { return path + ".partial"; }

private:
  void write_values(const std::string& group, const std::vector<std::int32_t>& rows, const std::vector<double>& values,
                    hsize_t cols);
  void write_fields(const Dynamics& dynamics, const std::vector<std::int32_t>& rows);
  std::uintmax_t frame_bytes() const;  // one frame on disk: positions, broken flags, fields, step and time
  std::string path_;
  MPI_Comm comm_;
  hid_t file_ = H5I_INVALID_HID;
  Network net_;                 // the strip (positions updated for the stress)
  std::vector<Angle> angles_;   // derived only for the stress
  FrameOptions options_;
  hsize_t frames_ = 0;
  std::vector<std::int64_t> frame_step_;
  std::vector<double> frame_time_;
};

// Everything a restart needs. Written by rank 0 (serial HDF5, atomically) to one of two files
// that alternate; read on every rank.
struct Checkpoint {
  GlobalState state;
  std::vector<Vec2> reference;  // the t = 0 positions (periodic images, crack-tip reference)
  ObservableSeries series;
  hsize_t frames = 0;           // run-file frames written up to this step
  std::string fingerprint;      // the physics of the run; a restart must match it
  WindowState window;           // a moving window's shifts (none without one)
};

std::string checkpoint_name(const std::string& run_path, int which);  // which = 0, 1
void write_checkpoint(const std::string& path, const Checkpoint& c);
Checkpoint read_checkpoint(const std::string& path);
// The newer readable one of the two checkpoints of `run_path`; InputError if neither is.
Checkpoint read_latest_checkpoint(const std::string& run_path);

// What crack measurements need from a finished run file: the unstrained reference strip, the
// parameters, each bond's break time (+inf: intact) and seed flag, and the time of the last frame.
// A moving-window run gives its history as one fixed strip (/window).
struct RunRecord {
  Network reference;
  Parameters parameters;
  std::vector<double> break_time;
  std::vector<std::uint8_t> seed;
  double t_end = 0;
  // /observables/resistance if the run sampled it (empty otherwise).
  std::vector<double> resistance_time, resistance;
  double intact_resistance = 0, layer_width = 0;  // R0; the grid's extent along x
};

RunRecord read_run_record(const std::string& path);  // InputError if the file lacks any of it

// A finished fracture run file (as opposed to a sample file): it has frames and a break history.
bool is_run_file(const std::string& path);

// One frame of a run file; the fields the run did not store are empty.
struct RunFrame {
  std::int64_t step = 0;
  double time = 0;
  Box box;
  std::vector<Grip> grip;
  std::vector<Vec2> position, velocity;
  std::vector<std::uint8_t> broken;
  std::vector<double> kinetic_energy;
  std::vector<std::array<double, 3>> stress;  // xx, yy, xy
};
hsize_t run_frame_count(const std::string& path);
// Frame `frame` (0-based; InputError naming the file and the range if there is no such frame).
RunFrame read_run_frame(const std::string& path, hsize_t frame);

}  // namespace crnfrac
