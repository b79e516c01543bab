#include "lammps_data.hpp"

#include <algorithm>
#include <fstream>
#include <numbers>
#include <stdexcept>

namespace rheovane::dem::tools {

void write_lammps_data(const std::string& path, const DemScene& scene) {
  const System& sys = *scene.system;
  if (scene.geometry != "seed_box") throw std::runtime_error("LAMMPS export is for the seed box only");
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
  const auto pos = sys.positions();
  const auto vel = sys.velocities();
  const auto rad = sys.radii();
  double zlo = 0.0, zhi = 0.0;
  for (const Vec3& p : pos) { zlo = std::min(zlo, p.z); zhi = std::max(zhi, p.z); }
  out.precision(17);
  out << "rheovane seed box (exported by rheovane-sim)\n\n" << pos.size() << " atoms\n4 atom types\n\n";
  out << "0 " << sys.config().box.lx << " xlo xhi\n0 " << sys.config().box.ly << " ylo yhi\n"
      << zlo - 2.0 << " " << zhi + 20.0 << " zlo zhi\n\nAtoms # sphere\n\n";
  auto type_of = [&](std::size_t i) {
    if (i < sys.grain_count()) return 1;
    for (std::size_t b = 0; b < sys.body_count(); ++b) {
      const Body& body = sys.body(static_cast<int>(b));
      if (i >= body.first && i < body.first + body.size()) {
        if (static_cast<int>(b) == scene.plate) return 2;
        if (static_cast<int>(b) == scene.probe) return 3;
        return 4;
      }
    }
    return 1;
  };
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const double dmt = 2.0 * rad[i];
    // Unit mass: density = m / (pi d^3 / 6).
    const double density = 1.0 / (std::numbers::pi * dmt * dmt * dmt / 6.0);
    double x = pos[i].x, y = pos[i].y;
    const double lx = sys.config().box.lx, ly = sys.config().box.ly;
    x -= lx * std::floor(x / lx);
    y -= ly * std::floor(y / ly);
    out << i + 1 << " " << type_of(i) << " " << dmt << " " << density << " " << x << " " << y << " " << pos[i].z << "\n";
  }
  out << "\nVelocities\n\n";
  for (std::size_t i = 0; i < pos.size(); ++i) {
    out << i + 1 << " " << vel[i].x << " " << vel[i].y << " " << vel[i].z << " 0 0 0\n";
  }
}

}  // namespace rheovane::dem::tools
