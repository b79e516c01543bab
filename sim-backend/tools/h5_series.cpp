#include "h5_series.hpp"

#include <hdf5.h>

#include <stdexcept>

namespace rheovane::dem::tools {
namespace {

void string_attribute(hid_t obj, const std::string& name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, type, value.empty() ? "" : value.c_str());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

void string_array_attribute(hid_t obj, const std::string& name, const std::vector<std::string>& values) {
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  const hsize_t dims[1] = {ptrs.size()};
  const hid_t space = H5Screate_simple(1, dims, nullptr);
  const hid_t attr = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, type, ptrs.data());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

hid_t group(hid_t parent, const char* name, const char* nx_class) {
  const hid_t g = H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) throw std::runtime_error(std::string("cannot create group ") + name);
  string_attribute(g, "NX_class", nx_class);
  return g;
}

void dataset(hid_t parent, const std::string& name, const std::vector<double>& v, const std::string& units) {
  const hsize_t dims[1] = {v.size()};
  const hid_t space = H5Screate_simple(1, dims, nullptr);
  const hid_t ds = H5Dcreate2(parent, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) {
    H5Sclose(space);
    throw std::runtime_error("cannot create dataset " + name);
  }
  if (!v.empty()) H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  string_attribute(ds, "units", units);  // the NeXus attribute name
  H5Dclose(ds);
  H5Sclose(space);
}

void string_dataset(hid_t parent, const std::string& name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t ds = H5Dcreate2(parent, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.empty() ? "" : value.c_str());
  H5Dclose(ds);
  H5Sclose(space);
  H5Tclose(type);
}

// The observable a viewer draws first: the probe's position (the box), else the top plate's height.
std::string default_signal(const Recorder& rec) {
  for (const char* name : {"probe_x", "top_z", "vane_theta"}) {
    if (rec.find(name)) return name;
  }
  for (const Column& c : rec.columns()) {
    if (c.name != "time") return c.name;
  }
  return "time";
}

}  // namespace

void write_series_h5(const std::string& path, const Recorder& rec, const std::vector<std::string>& notes,
                     const std::string& scene_text) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw std::runtime_error("cannot create HDF5 file '" + path + "': check the directory exists and is writable");
  // NeXus: /entry (NXentry) holds /entry/data (NXdata): every observable against time, one of
  // them the default signal, so that silx, nexpy or h5web draw it on opening.
  string_attribute(file, "default", "entry");
  const hid_t entry = group(file, "entry", "NXentry");
  string_attribute(entry, "default", "data");
  string_dataset(entry, "program_name", "rheovane-sim");
  std::string all;
  for (const std::string& n : notes) all += n + "\n";
  string_dataset(entry, "notes", all);
  string_dataset(entry, "scene", scene_text);  // the scene's own text, not only its path
  const hid_t data = group(entry, "data", "NXdata");
  std::vector<std::string> others;
  const std::string signal = default_signal(rec);
  for (const Column& c : rec.columns()) {
    dataset(data, c.name, c.values, c.unit);
    if (c.name != "time" && c.name != signal) others.push_back(c.name);
  }
  // Energy per unit time: the seed's "energy dissipated per unit time at the bottom and in the bulk".
  for (const char* name : {"injected", "dissipated_bottom", "dissipated_bulk"}) {
    if (rec.find(name)) {
      dataset(data, std::string(name) + "_rate", rec.rate(name), "m d^2/t0^3");
      others.push_back(std::string(name) + "_rate");
    }
  }
  string_attribute(data, "signal", signal);
  if (rec.find("time")) string_array_attribute(data, "axes", {"time"});
  if (!others.empty()) string_array_attribute(data, "auxiliary_signals", others);
  H5Gclose(data);
  H5Gclose(entry);
  H5Fclose(file);
}

}  // namespace rheovane::dem::tools
