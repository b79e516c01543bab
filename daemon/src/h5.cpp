#include "rheovane/daemon/h5.hpp"

#include <algorithm>
#include <cstring>

namespace rheovane::daemon::h5 {
namespace {

// HDF5 prints its own error stack to stderr by default; we report through exceptions instead.
// The setting is per thread in a thread-safe libhdf5 (Debian's), so each thread that opens or
// creates an object silences its own stack first.
void silence_this_thread() {
  thread_local const bool silenced = [] { return H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0; }();
  (void)silenced;
}

// No H5close at exit: every file is closed by its Handle before main returns, and a file whose
// close failed (a full disk, a file-size limit) made libhdf5 1.10's exit handler crash in
// H5F__close_cb while it tried to flush that file again (the daemon died with SIGSEGV after
// SIGTERM instead of exiting 0). Must run before any other HDF5 call: a static initializer.
struct NoCloseAtExit {
  NoCloseAtExit() {
    H5dont_atexit();
    silence_this_thread();
  }
};
const NoCloseAtExit no_close_at_exit;

// The most specific entry of HDF5's error stack ("file write failed: ... errno = 27, error
// message = 'File too large'"): what the user needs to act on, which the API's own failure
// ("cannot write omega") does not say.
herr_t take_innermost(unsigned n, const H5E_error2_t* e, void* out) {
  if (n == 0 && e && e->desc) *static_cast<std::string*>(out) = e->desc;
  return 1;  // one entry is enough
}

std::string hdf5_cause() {
  std::string cause;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, take_innermost, &cause);
  H5Eclear2(H5E_DEFAULT);
  return cause;
}

Error failure(const std::string& what) {
  const std::string cause = hdf5_cause();
  return Error("HDF5: " + what + (cause.empty() ? "" : " (" + cause + ")"));
}

hid_t check(hid_t id, const std::string& what) {
  silence_this_thread();  // for the next call on this thread (a writer's thread opens no file)
  if (id < 0) throw failure(what);
  return id;
}

Handle string_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.id(), H5T_VARIABLE);
  H5Tset_cset(t.id(), H5T_CSET_UTF8);
  return t;
}

}  // namespace

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    reset();
    id_ = o.id_;
    closer_ = o.closer_;
    o.id_ = H5I_INVALID_HID;
  }
  return *this;
}

void Handle::close(const std::string& what) {
  const hid_t id = id_;
  id_ = H5I_INVALID_HID;
  if (id >= 0 && closer_ && closer_(id) < 0) throw failure(what);
}

void flush(hid_t file, const std::string& what) {
  if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) throw failure(what);
}

void Handle::reset() {
  if (id_ >= 0 && closer_) closer_(id_);
  id_ = H5I_INVALID_HID;
}

Handle create_file(const std::string& path) {
  silence_this_thread();
  return {check(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "cannot create file " + path),
          H5Fclose};
}

Handle open_file_readonly(const std::string& path) {
  silence_this_thread();
  return {check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "cannot open file " + path), H5Fclose};
}

Handle open_file_readwrite(const std::string& path) {
  silence_this_thread();
  return {check(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), "cannot open file " + path + " for writing"), H5Fclose};
}

void remove_if_exists(hid_t parent, const std::string& name) {
  if (H5Lexists(parent, name.c_str(), H5P_DEFAULT) > 0) check(H5Ldelete(parent, name.c_str(), H5P_DEFAULT), "cannot remove " + name);
}

Handle create_group(hid_t parent, const std::string& name, const std::string& nx_class) {
  Handle g(check(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "cannot create group " + name),
           H5Gclose);
  if (!nx_class.empty()) write_attr(g.id(), "NX_class", nx_class);
  return g;
}

Handle open_group(hid_t parent, const std::string& name) {
  return {check(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), "no group " + name), H5Gclose};
}

bool exists(hid_t parent, const std::string& path) {
  // Check each component, as H5Lexists requires the intermediate links to exist.
  std::string partial;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t slash = path.find('/', start);
    partial = path.substr(0, slash == std::string::npos ? path.size() : slash);
    if (!partial.empty() && H5Lexists(parent, partial.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return true;
}

std::vector<std::string> child_names(hid_t group) {
  std::vector<std::string> names;
  H5G_info_t info;
  if (H5Gget_info(group, &info) < 0) return names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t n = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (n < 0) continue;
    std::string name(static_cast<std::size_t>(n), '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), static_cast<std::size_t>(n) + 1,
                       H5P_DEFAULT);
    names.push_back(name);
  }
  return names;
}

void write_attr(hid_t obj, const std::string& name, const std::string& value) {
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(check(H5Acreate2(obj, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT),
                    "cannot create attribute " + name),
              H5Aclose);
  const char* p = value.c_str();
  check(H5Awrite(attr.id(), type.id(), &p), "cannot write attribute " + name);
}

void write_attr(hid_t obj, const std::string& name, double value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(check(H5Acreate2(obj, name.c_str(), H5T_IEEE_F64LE, space.id(), H5P_DEFAULT, H5P_DEFAULT),
                    "cannot create attribute " + name),
              H5Aclose);
  check(H5Awrite(attr.id(), H5T_NATIVE_DOUBLE, &value), "cannot write attribute " + name);
}

void write_attr(hid_t obj, const std::string& name, std::int64_t value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(check(H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space.id(), H5P_DEFAULT, H5P_DEFAULT),
                    "cannot create attribute " + name),
              H5Aclose);
  check(H5Awrite(attr.id(), H5T_NATIVE_INT64, &value), "cannot write attribute " + name);
}

std::optional<std::string> read_attr_string(hid_t obj, const std::string& name) {
  if (H5Aexists(obj, name.c_str()) <= 0) return std::nullopt;
  Handle attr(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type = string_type();
  char* p = nullptr;
  if (H5Aread(attr.id(), type.id(), &p) < 0 || !p) return std::nullopt;
  std::string s(p);
  H5free_memory(p);
  return s;
}

std::optional<double> read_attr_double(hid_t obj, const std::string& name) {
  if (H5Aexists(obj, name.c_str()) <= 0) return std::nullopt;
  Handle attr(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose);
  double v = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_DOUBLE, &v) < 0) return std::nullopt;
  return v;
}

hid_t write_doubles(hid_t parent, const std::string& name, const std::vector<double>& v, const std::string& units) {
  const hsize_t n = v.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (n > 4096) {
    // Long sample records are chunked and compressed; short ones stay contiguous.
    const hsize_t chunk = std::min<hsize_t>(n, 65536);
    H5Pset_chunk(dcpl.id(), 1, &chunk);
    H5Pset_deflate(dcpl.id(), 4);
  }
  Handle ds(check(H5Dcreate2(parent, name.c_str(), H5T_IEEE_F64LE, space.id(), H5P_DEFAULT, dcpl.id(), H5P_DEFAULT),
                  "cannot create dataset " + name),
            H5Dclose);
  if (n > 0) check(H5Dwrite(ds.id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "cannot write " + name);
  if (!units.empty()) write_attr(ds.id(), "units", units);
  return 0;
}

void write_long_name(hid_t parent, const std::string& dataset, const std::string& long_name) {
  Handle ds(check(H5Dopen2(parent, dataset.c_str(), H5P_DEFAULT), "cannot open dataset " + dataset), H5Dclose);
  write_attr(ds.id(), "long_name", long_name);
}

void write_bytes(hid_t parent, const std::string& name, const std::vector<std::uint8_t>& v) {
  const hsize_t n = v.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  Handle ds(check(H5Dcreate2(parent, name.c_str(), H5T_STD_U8LE, space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                  "cannot create dataset " + name),
            H5Dclose);
  if (n > 0) check(H5Dwrite(ds.id(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "cannot write " + name);
}

void write_string(hid_t parent, const std::string& name, const std::string& value) {
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle ds(check(H5Dcreate2(parent, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                  "cannot create dataset " + name),
            H5Dclose);
  const char* p = value.c_str();
  check(H5Dwrite(ds.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "cannot write " + name);
}

void write_strings(hid_t parent, const std::string& name, const std::vector<std::string>& values) {
  Handle type = string_type();
  const hsize_t n = values.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  Handle ds(check(H5Dcreate2(parent, name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                  "cannot create dataset " + name),
            H5Dclose);
  std::vector<const char*> ptrs;
  for (const auto& s : values) ptrs.push_back(s.c_str());
  if (n > 0) check(H5Dwrite(ds.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()), "cannot write " + name);
}

std::vector<double> read_doubles(hid_t parent, const std::string& name) {
  Handle ds(check(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), "no dataset " + name), H5Dclose);
  Handle space(H5Dget_space(ds.id()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.id());
  std::vector<double> v(static_cast<std::size_t>(std::max<hssize_t>(n, 0)));
  if (!v.empty()) check(H5Dread(ds.id(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "cannot read " + name);
  return v;
}

std::optional<std::string> read_string(hid_t parent, const std::string& name) {
  if (H5Lexists(parent, name.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
  Handle ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle type = string_type();
  char* p = nullptr;
  if (H5Dread(ds.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p) < 0 || !p) return std::nullopt;
  std::string s(p);
  H5free_memory(p);
  return s;
}

std::vector<std::string> read_strings(hid_t parent, const std::string& name) {
  std::vector<std::string> out;
  if (H5Lexists(parent, name.c_str(), H5P_DEFAULT) <= 0) return out;
  Handle ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle space(H5Dget_space(ds.id()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.id());
  if (n <= 0) return out;
  Handle type = string_type();
  std::vector<char*> ptrs(static_cast<std::size_t>(n), nullptr);
  if (H5Dread(ds.id(), type.id(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0) return out;
  for (char* p : ptrs) {
    out.emplace_back(p ? p : "");
    if (p) H5free_memory(p);
  }
  return out;
}

}  // namespace rheovane::daemon::h5
