#pragma once
// What a system is made of besides free grains: analytic walls (the seed's flat floor, the rig's
// cylinder, conical floor and top plate), rigid bodies of glued grains with a chosen set of free
// degrees of freedom (probe: x; top plate: z; vane: rotation about z; driven plate: none), and the
// vertical vibration that drives the bottom plate or the container.
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "rheovane/dem/contact_law.hpp"
#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem {

// z = A sin(phase(t)); changing f keeps the phase continuous, so a sweep never jumps the plate.
struct Drive {
  double amplitude = 0.0;
  double frequency = 0.0;
  double phase_at_set = 0.0;
  double t_set = 0.0;

  double phase(double t) const { return phase_at_set + 2.0 * std::numbers::pi * frequency * (t - t_set); }
  double z(double t) const { return amplitude * std::sin(phase(t)); }
  double v(double t) const { return amplitude * 2.0 * std::numbers::pi * frequency * std::cos(phase(t)); }
  // Keeps the phase continuous unless `new_phase` is given (finite): a start at a turning point
  // (phase -pi/2) has no velocity jump.
  void set(double a, double f, double t, double new_phase = std::numeric_limits<double>::quiet_NaN()) {
    phase_at_set = std::isnan(new_phase) ? phase(t) : new_phase;
    t_set = t;
    amplitude = a;
    frequency = f;
  }
};

enum class WallShape : std::uint8_t {
  floor,     // plane z = z0, grains above
  ceiling,   // plane z = z0, grains below (the rig's top plate when attached to a body)
  cylinder,  // inner surface of radius `radius` about the z axis
  funnel,    // cone z = z0 + slope * r, grains above (the rig's conical floor, lowest at the axis)
};

struct Wall {
  WallShape shape = WallShape::floor;
  double z0 = 0.0;
  double radius = 0.0;
  double slope = 0.0;
  bool driven = false;  // moves with the Drive (the vibrated container)
  int body = -1;        // >= 0: z0 follows that body's z (a plate with mass), reactions go to it
  std::string name;
};

// A rigid body. Members are atoms (glued grains) placed at ref + Rz(angle) * offset.
struct Body {
  std::string name;
  AtomClass member_class = AtomClass::body;
  std::vector<Vec3> offsets;
  double member_radius = 0.5;
  double member_mass = 1.0;
  std::size_t first = 0;  // members occupy atoms [first, first + offsets.size()) after finalize()

  Vec3 ref{};
  Vec3 vel{};
  double angle = 0.0;
  double omega = 0.0;  // about z
  double mass = 1.0;
  double inertia_z = 1.0;
  std::array<bool, 3> free_translation{false, false, false};
  bool free_rotation_z = false;
  bool gravity = true;
  bool driven = false;  // z follows ref_rest.z + Drive::z (the seed's bottom plate)
  double z_rest = 0.0;
  Vec3 external_force{};
  double external_torque = 0.0;

  // Accumulated each step from contacts (members and attached walls).
  Vec3 force{};
  double torque = 0.0;

  std::size_t size() const { return offsets.size(); }
  bool moves_freely() const {
    return free_translation[0] || free_translation[1] || free_translation[2] || free_rotation_z;
  }
};

}  // namespace rheovane::dem
