#pragma once
// The few HDF5 calls the campaign's files need (NeXus groups, units, string attributes), each
// freeing what it opened; a failure throws std::runtime_error naming the object.
#include <hdf5.h>

#include <string>
#include <vector>

namespace rheovane::campaign::h5 {

void string_attribute(hid_t obj, const std::string& name, const std::string& value);
void string_array_attribute(hid_t obj, const std::string& name, const std::vector<std::string>& values);
void double_attribute(hid_t obj, const std::string& name, double value);
hid_t group(hid_t parent, const std::string& name, const char* nx_class);  // the caller closes it
void dataset(hid_t parent, const std::string& name, const std::vector<double>& v, const std::string& units);
void string_dataset(hid_t parent, const std::string& name, const std::string& value);

}  // namespace rheovane::campaign::h5
