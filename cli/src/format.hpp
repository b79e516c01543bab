#pragma once
// Text tables for the terminal: the sweep's points and its transitions.
#include <iosfwd>

#include <nlohmann/json.hpp>

namespace rheovane::cli {

void print_point_table(std::ostream& os, const nlohmann::json& points);
void print_transitions(std::ostream& os, const nlohmann::json& transitions);
void print_run_header(std::ostream& os, const nlohmann::json& run);
// "[#######.......] 12/34" style bar, width characters wide.
std::string progress_bar(std::size_t done, std::size_t total, int width = 30);

}  // namespace rheovane::cli
