#pragma once
// Network samples on disk: HDF5 in the H5MD 1.1 layout (docs/file-format.md).
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <variant>

#include "crnfrac/h5.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

// Free-form provenance and figures kept under /parameters as scalar attributes.
using ParameterValue = std::variant<double, std::int64_t, std::string>;
using Parameters = std::map<std::string, ParameterValue>;

struct Sample {
  Network network;
  Parameters parameters;
};

// Writes to a temporary file beside `path` and renames it into place, so an interrupted write
// never leaves a file that looks complete.
void write_sample(const std::string& path, const Network& net, const Parameters& parameters);

// Throws InputError naming the file and the missing or malformed object; a fracture run file
// (time-dependent /particles/network/position) is refused as such.
Sample read_sample(const std::string& path);
bool is_run_file(hid_t file);  // H5MD time-dependent positions: written by crnfrac fracture
// The pieces of read_sample: a network from <group>/{position,box,grip} and its bonds (a run file
// keeps its unstrained strip under /particles/reference, a window run its unrolled strip under
// /window/reference with /window/bonds), and /parameters.
Network read_network(hid_t file, const std::string& path, const std::string& group = "/particles/network",
                     const std::string& bonds_path = "/connectivity/bonds");
Parameters read_parameters(hid_t file, const std::string& path);

// H5MD pieces shared by every crnfrac file.
void write_h5md_header(hid_t file);
void write_parameters(hid_t file, const Parameters& parameters);
// <group> (default /particles/network): box, position, grip
// The H5MD box group of `particles`: dimension, boundary per axis, edges.
void write_box(hid_t particles, const Box& box);
void write_particles(hid_t file, const Network& net, const std::string& group = "/particles/network");
void write_bonds(hid_t file, const Network& net);      // /connectivity/bonds

// Runs `write(file)` on a temporary HDF5 file, closes it (checked), makes it durable and renames
// it to `path`. On any failure the temporary file is removed and nothing appears under `path`.
template <typename Fn>
void write_atomically(const std::string& path, Fn&& write);
// The same for a text file: `write(FILE*)` may use fmt::print (which throws on a write error).
template <typename Fn>
void write_text_atomically(const std::string& path, Fn&& write);
// fsyncs `temporary` and renames it to `path` (InputError naming `path` if it cannot).
void commit_temporary(const std::string& temporary, const std::string& path);
std::string temporary_name(const std::string& path);
// Removes `temporary` and rethrows the exception in flight, an InputError naming `path` (the
// final name) instead of the temporary one.
[[noreturn]] void abandon_temporary(const std::string& temporary, const std::string& path);
std::FILE* open_temporary(const std::string& temporary, const std::string& path);
void close_temporary(std::FILE* file, const std::string& path);  // checks buffered writes and the close

template <typename Fn>
void write_atomically(const std::string& path, Fn&& write) {
  const std::string tmp = temporary_name(path);
  try {
    h5::Handle file = h5::create_file(tmp);
    write(file.get());
    h5::close_file(file);
    commit_temporary(tmp, path);
  } catch (...) {
    abandon_temporary(tmp, path);
  }
}

template <typename Fn>
void write_text_atomically(const std::string& path, Fn&& write) {
  const std::string tmp = temporary_name(path);
  std::FILE* file = nullptr;
  try {
    file = open_temporary(tmp, path);
    write(file);
    close_temporary(std::exchange(file, nullptr), path);
    commit_temporary(tmp, path);
  } catch (...) {
    if (file) std::fclose(file);
    abandon_temporary(tmp, path);
  }
}

}  // namespace crnfrac
