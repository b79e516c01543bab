#pragma once
// `rheovane plot RUN... [--what sweep|spectrum|theta|dz] [--point N] -o FILE.png|.svg|.pdf`:
// figures for the lab notebook with PLplot (Debian's libplplot-dev, cairo drivers): omega(f)
// with error bars, regimes, f1 +- err, f2 and the theory line; several runs overlaid; a point's
// Delta Z spectrum with f, 2f, 3f and f/2 marked; theta(t) with its fitted slope; Delta Z(t);
// and a rheovane-sim output's probe velocity, top-plate height and energies against time.
#include <CLI/CLI.hpp>

#include "commands.hpp"

namespace rheovane::cli {

void add_plot_command(CLI::App& app, GlobalOptions& g, int& exit_code);

}  // namespace rheovane::cli
