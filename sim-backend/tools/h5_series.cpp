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

void dataset(hid_t file, const std::string& name, const std::vector<double>& v, const std::string& unit) {
  const hsize_t dims[1] = {v.size()};
  const hid_t space = H5Screate_simple(1, dims, nullptr);
  const hid_t ds = H5Dcreate2(file, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) {
    H5Sclose(space);
    throw std::runtime_error("cannot create dataset " + name);
  }
  if (!v.empty()) H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  string_attribute(ds, "unit", unit);
  H5Dclose(ds);
  H5Sclose(space);
}

}  // namespace

void write_series_h5(const std::string& path, const Recorder& rec, const std::vector<std::string>& notes,
                     const std::string& scene_text) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw std::runtime_error("cannot create HDF5 file '" + path + "': check the directory exists and is writable");
  for (const Column& c : rec.columns()) dataset(file, c.name, c.values, c.unit);
  // Energy per unit time: the seed's "energy dissipated per unit time at the bottom and in the bulk".
  for (const char* name : {"injected", "dissipated_bottom", "dissipated_bulk"}) {
    if (rec.find(name)) dataset(file, std::string(name) + "_rate", rec.rate(name), "m d^2/t0^3");
  }
  std::string all;
  for (const std::string& n : notes) all += n + "\n";
  string_attribute(file, "notes", all);
  string_attribute(file, "scene", scene_text);
  H5Fclose(file);
}

}  // namespace rheovane::dem::tools
