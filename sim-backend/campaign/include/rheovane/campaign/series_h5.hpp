#pragma once
// Writes a recorder's columns (and rates of the cumulative energy columns) to a NeXus HDF5 file:
// /entry (NXentry: the scene's text, its notes) and /entry/data (NXdata: one 1-D dataset per
// observable with its "units", against "time", with a default signal for viewers).
#include <string>
#include <vector>

#include "rheovane/dem/observables.hpp"

namespace rheovane::campaign {

// Throws std::runtime_error naming the file when HDF5 fails.
void write_series_h5(const std::string& path, const dem::Recorder& rec, const std::vector<std::string>& notes,
                     const std::string& scene_text);

}  // namespace rheovane::campaign
