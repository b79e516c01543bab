#include "rheovane/campaign/series_h5.hpp"

#include <hdf5.h>

#include <stdexcept>

#include "h5_util.hpp"

namespace rheovane::campaign {
namespace {

using namespace h5;
using dem::Column;
using dem::Recorder;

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

}  // namespace rheovane::campaign
