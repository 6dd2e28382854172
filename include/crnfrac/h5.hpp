#pragma once
// Thin RAII layer over the HDF5 C API: just what crnfrac's H5MD files need. Every failure is
// an InputError naming the file and the object, so bad files and full disks give one clear line.
#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace crnfrac::h5 {

// Owns one hid_t and closes it with the matching H5*close.
class Handle {
public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) { reset(); id_ = std::exchange(o.id_, H5I_INVALID_HID); close_ = o.close_; }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  // Closes now and returns the status of the close (the destructor cannot report it).
  herr_t close() {
    const herr_t status = id_ >= 0 && close_ ? close_(id_) : 0;
    id_ = H5I_INVALID_HID;
    return status;
  }

private:
  void reset() { close(); }
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

// Silences HDF5's own error printing; crnfrac reports errors itself.
void quiet_errors();

// While a CollectiveScope lives (on every rank of `comm`, around the same sequence of calls on a
// file opened with the MPI-IO driver), every checked call below agrees its outcome over `comm`:
// a failure on any rank (a full disk) raises the same InputError on every rank, so no rank is
// left waiting in a collective call that the others have abandoned.
class CollectiveScope {
public:
  CollectiveScope(MPI_Comm comm, std::string file);
  ~CollectiveScope();
  CollectiveScope(const CollectiveScope&) = delete;
  CollectiveScope& operator=(const CollectiveScope&) = delete;
};
// Inside a CollectiveScope: agrees whether a call succeeded on every rank; raises InputError
// "<the scope's file>: cannot <what>: <reason>" on every rank if it failed on any.
void agree(bool ok, const std::string& what);
// Inside a CollectiveScope, before writing about `bytes` to the scope's file: raises InputError
// on every rank if its disk has less free space. Parallel HDF5 cannot always recover from a
// failed write (a rank may leave an internal collective early), so a full disk is caught first.
void reserve_space(std::uintmax_t bytes, const std::string& what);

// Raises InputError "<file of object>: cannot <what>: <reason>" if !ok (collectively inside a
// CollectiveScope). The reason comes from HDF5's error stack (errno), e.g. "disk full".
void require(bool ok, hid_t object, const std::string& what);
// Closes a file from create_file and writes it to its path: a failure (a full disk) is an
// InputError naming the file.
void close_file(Handle& file);

// A new serial file, built in memory: close_file (not the destructor) writes it to `path`.
Handle create_file(const std::string& path);
Handle open_file(const std::string& path);       // read-only; InputError if unreadable or not HDF5
std::string file_name(hid_t object);             // the name of the file holding `object`
Handle create_group(hid_t parent, const std::string& name);
Handle open_group(hid_t parent, const std::string& name, const std::string& file);
bool exists(hid_t parent, const std::string& path);
bool is_group(hid_t parent, const std::string& path);  // exists and is a group

// Datasets of rank 1 or 2 (dims.size()), contiguous, row-major.
void write(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims, const double* data);
void write(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims, const std::int32_t* data);
void write(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims, const std::int8_t* data);
std::vector<hsize_t> shape(hid_t parent, const std::string& name, const std::string& file);
std::vector<double> read_doubles(hid_t parent, const std::string& name, const std::string& file);
std::vector<std::int64_t> read_integers(hid_t parent, const std::string& name, const std::string& file);

void write_attribute(hid_t object, const std::string& name, double value);
void write_attribute(hid_t object, const std::string& name, std::int64_t value);
void write_attribute(hid_t object, const std::string& name, const std::string& value);
void write_attribute(hid_t object, const std::string& name, const std::vector<std::int32_t>& value);
void write_attribute(hid_t object, const std::string& name, const std::vector<std::string>& value);
void write_reference_attribute(hid_t object, const std::string& name, hid_t file, const std::string& target);
std::vector<std::string> read_string_list_attribute(hid_t object, const std::string& name, const std::string& where);

// Attribute names and values of a group: doubles, integers and strings, as text for display.
struct AttributeValue {
  enum class Kind { real, integer, text } kind;
  double real = 0.0;
  std::int64_t integer = 0;
  std::string text;
};
std::vector<std::pair<std::string, AttributeValue>> read_attributes(hid_t object);

}  // namespace crnfrac::h5
