#pragma once
// Thin RAII layer over the HDF5 C API: just what crnfrac's H5MD files need. Every failure is
// an InputError naming the file and the object, so bad files give one clear line.
#include <hdf5.h>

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

private:
  void reset() { if (id_ >= 0 && close_) close_(id_); id_ = H5I_INVALID_HID; }
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

// Silences HDF5's own error printing; crnfrac reports errors itself.
void quiet_errors();

// Truncates; serial driver. Errors name `shown_as` (the final name of an atomically written file).
Handle create_file(const std::string& path, const std::string& shown_as = {});
Handle open_file(const std::string& path);       // read-only; InputError if unreadable or not HDF5
Handle create_group(hid_t parent, const std::string& name);
Handle open_group(hid_t parent, const std::string& name, const std::string& file);
bool exists(hid_t parent, const std::string& path);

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
