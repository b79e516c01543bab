#pragma once
// Read-only access to the HDF5 files rheovane writes (run files, rheovane-sim output) for the
// CLI's local commands (analyze, plot): datasets of numbers or strings, and attributes, each
// missing one reported by its path. Errors are H5Error (a std::runtime_error) naming the path.
#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace rheovane::cli {

struct H5Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline bool is_hdf5(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in.gcount() == 8 && std::string(sig, 8) == std::string("\x89HDF\r\n\x1a\n", 8);
}

class H5File {
 public:
  explicit H5File(const std::string& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported by us, not printed by HDF5
    id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id_ < 0) throw H5Error("cannot open HDF5 file " + path);
  }
  ~H5File() {
    if (id_ >= 0) H5Fclose(id_);
  }
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;

  [[nodiscard]] bool exists(const std::string& p) const {
    // Check each level, as H5Lexists requires the parents to exist.
    std::size_t pos = 0;
    while ((pos = p.find('/', pos + 1)) != std::string::npos)
      if (H5Lexists(id_, p.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
    return H5Lexists(id_, p.c_str(), H5P_DEFAULT) > 0;
  }

  template <class T>
  std::vector<T> read(const std::string& p, hid_t type) const {
    if (!exists(p)) throw H5Error("no dataset " + p + " in the file");
    const hid_t ds = H5Dopen2(id_, p.c_str(), H5P_DEFAULT);
    if (ds < 0) throw H5Error("cannot open dataset " + p);
    const hid_t space = H5Dget_space(ds);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    std::vector<T> v(n > 0 ? static_cast<std::size_t>(n) : 0);
    herr_t rc = 0;
    if (!v.empty()) rc = H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(space);
    H5Dclose(ds);
    if (rc < 0) throw H5Error("cannot read dataset " + p);
    return v;
  }

  [[nodiscard]] std::vector<std::string> children(const std::string& group) const {
    std::vector<std::string> names;
    if (!exists(group)) return names;
    const hid_t g = H5Gopen2(id_, group.c_str(), H5P_DEFAULT);
    if (g < 0) return names;
    H5G_info_t info;
    if (H5Gget_info(g, &info) >= 0) {
      for (hsize_t i = 0; i < info.nlinks; ++i) {
        char buf[256];
        const ssize_t len = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, buf, sizeof buf, H5P_DEFAULT);
        if (len > 0) names.emplace_back(buf, static_cast<std::size_t>(std::min<ssize_t>(len, 255)));
      }
    }
    H5Gclose(g);
    return names;
  }

  [[nodiscard]] std::optional<double> attr_double(const std::string& obj, const std::string& name) const {
    if (!exists(obj) || H5Aexists_by_name(id_, obj.c_str(), name.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
    const hid_t a = H5Aopen_by_name(id_, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    double v = 0;
    const herr_t rc = H5Aread(a, H5T_NATIVE_DOUBLE, &v);
    H5Aclose(a);
    if (rc < 0) return std::nullopt;
    return v;
  }

  // A string attribute (fixed or variable length), or nothing.
  [[nodiscard]] std::optional<std::string> attr_string(const std::string& obj, const std::string& name) const {
    if (!exists(obj) || H5Aexists_by_name(id_, obj.c_str(), name.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
    const hid_t a = H5Aopen_by_name(id_, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    const hid_t type = H5Aget_type(a);
    std::optional<std::string> out;
    if (H5Tget_class(type) == H5T_STRING) {
      if (H5Tis_variable_str(type) > 0) {
        char* text = nullptr;
        const hid_t mem = H5Tcopy(H5T_C_S1);
        H5Tset_size(mem, H5T_VARIABLE);
        H5Tset_cset(mem, H5Tget_cset(type));
        if (H5Aread(a, mem, &text) >= 0 && text) {
          out = std::string(text);
          H5free_memory(text);
        }
        H5Tclose(mem);
      } else {
        std::string buf(H5Tget_size(type), '\0');
        if (H5Aread(a, type, buf.data()) >= 0) out = std::string(buf.c_str());
      }
    }
    H5Tclose(type);
    H5Aclose(a);
    return out;
  }

  // A 1-D dataset of variable-length strings (e.g. /entry/data/regime).
  [[nodiscard]] std::vector<std::string> read_strings(const std::string& p) const {
    if (!exists(p)) throw H5Error("no dataset " + p + " in the file");
    const hid_t ds = H5Dopen2(id_, p.c_str(), H5P_DEFAULT);
    const hid_t space = H5Dget_space(ds);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    std::vector<char*> raw(static_cast<std::size_t>(std::max<hssize_t>(n, 0)), nullptr);
    const hid_t file_type = H5Dget_type(ds);
    const hid_t mem = H5Tcopy(H5T_C_S1);
    H5Tset_size(mem, H5T_VARIABLE);
    H5Tset_cset(mem, H5Tget_cset(file_type));  // UTF-8 in the file: HDF5 converts no charset
    H5Tclose(file_type);
    std::vector<std::string> out;
    if (!raw.empty() && H5Dread(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) >= 0) {
      for (char* r : raw) out.emplace_back(r ? r : "");
      H5Dvlen_reclaim(mem, space, H5P_DEFAULT, raw.data());
    }
    H5Tclose(mem);
    H5Sclose(space);
    H5Dclose(ds);
    if (out.size() != raw.size()) throw H5Error("cannot read the strings of " + p);
    return out;
  }

 private:
  hid_t id_ = -1;
};

}  // namespace rheovane::cli
