#pragma once
// A thin RAII layer over the HDF5 C API: the few operations the run files need (groups,
// attributes, 1-D datasets of doubles, bytes and strings), with errors that name the path.
#include <hdf5.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace rheovane::daemon::h5 {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Owns one hid_t and closes it with the matching H5?close.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(Handle&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }
  void reset();
  // reset(), but a failure to close (the data HDF5 still held could not be written) throws Error
  // naming `what` and HDF5's own cause.
  void close(const std::string& what);
  [[nodiscard]] hid_t id() const { return id_; }
  [[nodiscard]] bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// Writes what HDF5 holds for the file to the disk; throws Error with the cause (a full disk, a
// file-size limit) instead of letting a later close fail where nobody looks.
void flush(hid_t file, const std::string& what);
Handle create_file(const std::string& path);  // truncates
Handle open_file_readonly(const std::string& path);
Handle open_file_readwrite(const std::string& path);
// Removes the link `name` from `parent` when there is one (to write an object again).
void remove_if_exists(hid_t parent, const std::string& name);
Handle create_group(hid_t parent, const std::string& name, const std::string& nx_class);
Handle open_group(hid_t parent, const std::string& name);
bool exists(hid_t parent, const std::string& path);
std::vector<std::string> child_names(hid_t group);

void write_attr(hid_t obj, const std::string& name, const std::string& value);
// NeXus's axis label of a field (silx, NeXpy and nexusformat draw it on the plot's axis).
void write_long_name(hid_t parent, const std::string& dataset, const std::string& long_name);
void write_attr(hid_t obj, const std::string& name, double value);
void write_attr(hid_t obj, const std::string& name, std::int64_t value);
std::optional<std::string> read_attr_string(hid_t obj, const std::string& name);
std::optional<double> read_attr_double(hid_t obj, const std::string& name);  // integer attributes too

// 1-D datasets; `units` (if not empty) becomes the NeXus units attribute.
hid_t write_doubles(hid_t parent, const std::string& name, const std::vector<double>& v, const std::string& units = "");
void write_bytes(hid_t parent, const std::string& name, const std::vector<std::uint8_t>& v);
void write_string(hid_t parent, const std::string& name, const std::string& value);
void write_strings(hid_t parent, const std::string& name, const std::vector<std::string>& values);
std::vector<double> read_doubles(hid_t parent, const std::string& name);
std::optional<std::string> read_string(hid_t parent, const std::string& name);
std::vector<std::string> read_strings(hid_t parent, const std::string& name);

}  // namespace rheovane::daemon::h5
