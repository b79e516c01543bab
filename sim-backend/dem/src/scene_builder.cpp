// Scene tables -> DEM systems. The seed's box is built in reduced units directly; the rig is described
// in SI and converted once through Units (d = grain diameter, m = grain mass, g = 10 d/t0^2).
#include "rheovane/dem/scene_builder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "rheovane/dem/scene_values.hpp"

namespace rheovane::dem {
namespace {

// dem.simd: the widest contact-law lanes a run may use (the CPU may offer less; all give the same bits).
SimdLevel simd_level_of(const std::string& name) {
  if (name == "avx512") return SimdLevel::avx512;
  if (name == "avx2") return SimdLevel::avx2;
  if (name == "baseline") return SimdLevel::baseline;
  throw std::invalid_argument("dem.simd must be \"avx512\", \"avx2\" or \"baseline\", got \"" + name + "\"");
}

// Portable uniform [0,1) from a fixed engine, so a seed gives the same packing on every libstdc++.
struct Rng {
  std::mt19937_64 gen;
  explicit Rng(std::uint64_t seed) : gen(seed) {}
  double uniform() { return static_cast<double>(gen() >> 11) * (1.0 / 9007199254740992.0); }
  double symmetric(double a) { return a * (2.0 * uniform() - 1.0); }
};

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(5);
  os << v;
  return os.str();
}

struct ContactChoice {
  double kn_g, kn_b, kn_w, gamma_n, mu, kt_over_kn;
  double gamma_w = -1.0;  // grain-wall damping when it differs from gamma_n (rig, stiffness in SI); < 0: gamma_n
  double mu_w = -1.0;     // grain-wall friction when it differs from mu (rig); < 0: mu
  double mu_roll = 0.0;   // rolling resistance, grains with grains, the bottom and bodies (0: off)
  double mu_roll_w = 0.0; // rolling resistance at the walls
  double gamma_wall() const { return gamma_w < 0.0 ? gamma_n : gamma_w; }
};

// contact.mu_roll (and contact.mu_roll_w for the walls, mu_roll unless given): the rolling
// resistance's coefficient, a torque up to mu_roll R* |F_n|. 0, the default, leaves the effect off.
void read_rolling(const toml::table& t, ContactChoice& c) {
  c.mu_roll = scene_value(t, "contact.mu_roll", 0.0, 0.0, 10.0);
  c.mu_roll_w = scene_value(t, "contact.mu_roll_w", c.mu_roll, 0.0, 10.0);
}

ContactTable contact_table_of(const ContactChoice& c) {
  ContactTable table = make_contact_table(c.kn_g, c.kn_b, c.kn_w, c.kt_over_kn, c.gamma_n, c.mu);
  table.wall.gamma_n = c.gamma_wall();
  if (c.mu_w >= 0.0) table.wall.mu = c.mu_w;
  for (ContactParams& p : table.pair) p.mu_roll = c.mu_roll;
  table.wall.mu_roll = c.mu_roll_w;
  return table;
}

// kn from e with the seed's formula (grain mass m = 1 in reduced units), unless kn is given directly.
ContactChoice read_contacts(const toml::table& t, std::vector<std::string>& notes) {
  ContactChoice c{};
  c.gamma_n = scene_value(t, "contact.gamma_n", 50.0, 0.0, 1e6);
  c.mu = scene_value(t, "contact.mu", 0.5, 0.0, 10.0);
  c.kt_over_kn = scene_value(t, "contact.kt_over_kn", 2.0 / 7.0, 0.0, 10.0);
  auto pick = [&](const char* e_key, const char* kn_key, double e_default, const char* what) {
    const bool has_e = scene_has(t, e_key), has_kn = scene_has(t, kn_key);
    if (has_e && has_kn) {
      throw std::invalid_argument(std::string("give either ") + e_key + " or " + kn_key + ", not both");
    }
    double kn = 0.0;
    if (has_kn) {
      kn = scene_value(t, kn_key, 0.0, 1e-12, 1e15);
    } else {
      const double e = scene_value(t, e_key, e_default, 1e-6, 1.0);
      if (e >= 1.0 || c.gamma_n <= 0.0) {
        throw std::invalid_argument(std::string(e_key) + " = " + fmt(e) + " with gamma_n = " + fmt(c.gamma_n) +
                                    " gives no finite stiffness: for an elastic run set " + kn_key +
                                    " and gamma_n = 0");
      }
      kn = kn_from_restitution(e, c.gamma_n, 1.0);
    }
    notes.push_back(std::string(what) + ": kn = " + fmt(kn) + " (e = " + fmt(restitution_of(kn, c.gamma_n, 0.5)) +
                    " for two grains)");
    return kn;
  };
  c.kn_g = pick("contact.e_g", "contact.kn_g", 0.8831, "grain-grain");
  c.kn_b = pick("contact.e_b", "contact.kn_b", restitution_of(c.kn_g, c.gamma_n, 0.5), "grain-bottom");
  c.kn_w = scene_has(t, "contact.kn_w") ? scene_value(t, "contact.kn_w", 0.0, 1e-12, 1e15) : c.kn_b;
  read_rolling(t, c);
  return c;
}

SystemConfig read_config(const toml::table& t, const ContactChoice& c, bool has_walls, bool has_bottom, int threads,
                         std::vector<std::string>& notes) {
  SystemConfig cfg;
  cfg.contacts = contact_table_of(c);
  cfg.min_steps_per_contact = scene_value(t, "dem.min_steps_per_contact", 8.0, 1.0, 1e4);
  cfg.skin = scene_value(t, "dem.skin", 0.25, 1e-3, 2.0);
  cfg.sort_every = static_cast<int>(scene_value(t, "dem.sort_every", 20, 0, 1e6));
  cfg.inner_skin_fraction = scene_value(t, "dem.inner_skin_fraction", cfg.inner_skin_fraction, 0.01, 1.0);
  const auto scene_threads = static_cast<int>(scene_value(t, "dem.threads", 1, 1, 256));  // checked even when overridden
  cfg.threads = threads > 0 ? threads : scene_threads;
  if (scene_has(t, "dem.wide_simd")) {
    throw std::invalid_argument("dem.wide_simd was replaced by dem.simd: \"baseline\" for wide_simd = false, \"avx512\" "
                                "(the default, the widest the CPU has) for true");
  }
  cfg.simd = simd_level_of(scene_string(t, "dem.simd", "avx512"));
  cfg.effects.friction = scene_bool(t, "effects.friction", true);
  cfg.effects.rotations = scene_bool(t, "effects.rotations", true);
  cfg.effects.ledger = scene_bool(t, "effects.ledger", true);
  cfg.effects.rolling = c.mu_roll > 0.0 || c.mu_roll_w > 0.0;
  if (cfg.effects.rolling && !(cfg.effects.rotations && cfg.effects.friction)) {
    throw std::invalid_argument("contact.mu_roll = " + fmt(c.mu_roll) + " (mu_roll_w = " + fmt(c.mu_roll_w) +
                                ") resists the grains' rolling, which needs effects.rotations = true and "
                                "effects.friction = true: turn those on or set contact.mu_roll = 0");
  }
  const bool gravity = scene_bool(t, "effects.gravity", true);
  cfg.gravity = {0.0, 0.0, gravity ? -scene_value(t, "dem.g", 10.0, 0.0, 1e6) : 0.0};
  cfg.watchdogs.overlap_warn = scene_value(t, "dem.overlap_warn", 0.02, 0.0, 1.0);
  cfg.watchdogs.overlap_stop = scene_value(t, "dem.overlap_stop", 0.10, 0.0, 1.0);
  // dt: a number, or "auto" = the largest dt meeting both stability rules for the stiffest contact.
  (void)scene_has(t, "dem.dt");  // read below as a number or "auto"
  auto dt_view = t.at_path("dem.dt");
  if (dt_view && dt_view.is_string()) {
    if (*dt_view.value<std::string>() != "auto") throw std::invalid_argument("dem.dt must be a number or \"auto\"");
    double dt = 1e300;
    auto consider = [&](double kn, double gamma, double meff) {
      const double tc = contact_time(kn, gamma, meff);
      dt = std::min(dt, 1.9 / natural_frequency(kn, meff));
      if (std::isfinite(tc)) dt = std::min(dt, tc / cfg.min_steps_per_contact);
    };
    consider(c.kn_g, c.gamma_n, 0.5);
    if (has_bottom) consider(c.kn_b, c.gamma_n, 0.5);
    if (has_walls) consider(c.kn_w, c.gamma_wall(), 1.0);
    cfg.dt = dt;
    notes.push_back("dt = auto -> " + fmt(dt) + " (min " + fmt(cfg.min_steps_per_contact) + " steps per contact)");
  } else {
    cfg.dt = scene_value(t, "dem.dt", 5e-4, 1e-9, 1.0);
  }
  return cfg;
}

void read_run(const toml::table& t, DemScene& s, double dt, double time_scale) {
  s.run_time = scene_value(t, "run.time", 10.0 * time_scale, 0.0, 1e12) / time_scale;
  if (scene_has(t, "run.steps")) s.run_time = scene_value(t, "run.steps", 0, 0, 1e15) * dt;
  s.settle_time = scene_value(t, "run.settle_time", 0.0, 0.0, 1e12) / time_scale;
  s.sample_every = scene_value(t, "observables.every", 0.05 * time_scale, 1e-12, 1e12) / time_scale;
  s.observables.clear();
  (void)scene_has(t, "observables.record");
  if (auto arr = t.at_path("observables.record").as_array()) {
    for (const auto& el : *arr) {
      auto name = el.value<std::string>();
      const auto& known = known_observables();
      if (!name || std::find(known.begin(), known.end(), *name) == known.end()) {
        std::string list;
        for (const auto& k : known) list += k + " ";
        throw std::invalid_argument("observables.record: unknown entry; known: " + list);
      }
      s.observables.push_back(*name);
    }
  } else {
    s.observables = known_observables();
  }
}

// Square lattice of glued grains in the periodic cell: the seed's "closed packed" plates.
Body lattice_plate(const std::string& name, double lx, double ly, double z, Rng& rng, double jitter) {
  Body b;
  b.name = name;
  const int nx = static_cast<int>(std::floor(lx + 1e-9)), ny = static_cast<int>(std::floor(ly + 1e-9));
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      b.offsets.push_back({(ix + 0.5) * lx / nx, (iy + 0.5) * ly / ny, rng.symmetric(jitter)});
    }
  }
  b.ref = {0.0, 0.0, z};
  return b;
}

DemScene build_seed_box(const toml::table& t, std::uint64_t seed, int threads) {
  DemScene s;
  s.geometry = "seed_box";
  Rng rng(seed);
  const double lx = scene_value(t, "box.lx", 20.0, 3.0, 1e4);
  const double ly = scene_value(t, "box.ly", 5.0, 3.0, 1e4);
  const auto n = static_cast<std::size_t>(scene_value(t, "box.grains", 1000, 0, 1e8));
  const bool probe_on = scene_bool(t, "effects.probe", true);
  const bool top_on = scene_bool(t, "effects.top_plate", true);
  const double spacing = scene_value(t, "box.fill_spacing", 1.05, 1.0, 10.0);
  const ContactChoice c = read_contacts(t, s.notes);
  SystemConfig cfg = read_config(t, c, false, true, threads, s.notes);
  cfg.box = {true, true, lx, ly};
  s.system = std::make_unique<System>(cfg);
  System& sys = *s.system;

  // Probe: a cross of 5 glued grains in the y-z plane, moving in x only under F.
  const double probe_z = scene_value(t, "box.probe_height", 5.0, 1.0, 1e6);
  const Vec3 probe_ref{lx / 2.0, ly / 2.0, probe_z};
  const std::vector<Vec3> cross = {{0, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  // Grains on a loose lattice above the plate, skipping the probe's place; small random offsets.
  const int nx = std::max(1, static_cast<int>(std::floor(lx / spacing))),
            ny = std::max(1, static_cast<int>(std::floor(ly / spacing)));
  std::size_t placed = 0;
  double z_top = 0.5;
  for (int layer = 0; placed < n; ++layer) {
    const double z = 1.0 + spacing * layer;
    for (int iy = 0; iy < ny && placed < n; ++iy) {
      for (int ix = 0; ix < nx && placed < n; ++ix) {
        Vec3 p{(ix + 0.5) * lx / nx, (iy + 0.5) * ly / ny, z};
        bool clash = false;
        if (probe_on) {
          for (const Vec3& o : cross) {
            Vec3 d = p - (probe_ref + o);
            d.x -= lx * std::nearbyint(d.x / lx);
            d.y -= ly * std::nearbyint(d.y / ly);
            if (norm2(d) < spacing * spacing) clash = true;
          }
        }
        if (clash) continue;
        p.x += rng.symmetric(0.02);
        p.y += rng.symmetric(0.02);
        sys.add_grain(p, {rng.symmetric(0.1), rng.symmetric(0.1), rng.symmetric(0.1)}, 0.5, 1.0);
        ++placed;
        z_top = std::max(z_top, z);
      }
    }
    if (layer > 100000) throw std::invalid_argument("box too small for the requested grains");
  }
  Body plate = lattice_plate("bottom plate", lx, ly, 0.0, rng, scene_value(t, "box.plate_jitter", 0.0, 0.0, 0.5));
  plate.member_class = AtomClass::bottom;
  plate.driven = true;
  plate.mass = static_cast<double>(plate.offsets.size());
  s.plate = sys.add_body(plate);
  if (probe_on) {
    Body probe;
    probe.name = "probe";
    probe.offsets = cross;
    probe.ref = probe_ref;
    probe.mass = 5.0;
    probe.free_translation = {true, false, false};
    probe.gravity = false;  // y and z are held (the seed): gravity would only load the constraint
    probe.external_force = {scene_value(t, "box.probe_force", 500.0, -1e12, 1e12), 0.0, 0.0};
    s.probe = sys.add_body(probe);
  }
  if (top_on) {
    // Above the grains and above the probe's upper arm, never inside either.
    const double below = std::max(z_top, probe_on ? probe_z + 1.0 : 0.0);
    Body top = lattice_plate("top plate", lx, ly, below + scene_value(t, "box.top_gap", 1.5, 1.0, 1e6), rng, 0.0);
    top.mass = scene_value(t, "box.top_mass", static_cast<double>(top.offsets.size()), 1e-6, 1e12);
    top.free_translation = {false, false, true};
    s.top = sys.add_body(top);
  }
  s.drive_amplitude = scene_value(t, "drive.amplitude", 0.1, 0.0, 1e3);
  s.drive_frequency = scene_value(t, "drive.frequency", 1.0, 0.0, 1e6);
  read_run(t, s, cfg.dt, 1.0);
  s.notes.push_back("seed box " + fmt(lx) + " x " + fmt(ly) + " d, " + std::to_string(n) + " grains, dt = " + fmt(cfg.dt));
  return s;
}

// The seed's materials (4 mm spheres): grain mass (the seed's, kg; kept in step with rheovane::sim's
// table); the restitution coefficient of a collision, which the seed does not give (docs/PHYSICS.md,
// "The emulated rig"): steel's is the one its MD's kn = 2e5 gives at gamma_n = 50/t0; glass's follows
// from the seed's (1 - e^2) f2 = const with its f2 = 5 f1 for glass against 3.5 f1 for steel; delrin's
// is a polymer's (more viscoelastic loss than steel), 0.85; and Young's modulus and Poisson's ratio
// (handbook values), for the contact's stiffness.
struct RigMaterial {
  double mass_kg, e, young_pa, poisson;
};
RigMaterial rig_material(const std::string& name) {
  if (name == "steel") return {0.267e-3, 0.8831, 200e9, 0.29};
  if (name == "glass") return {0.0854e-3, 0.92, 63e9, 0.22};
  if (name == "delrin") return {0.0462e-3, 0.85, 2.9e9, 0.35};
  throw std::invalid_argument("unknown material '" + name + "': use one of steel, glass, delrin");
}

// Hertz's contact of two spheres of diameter d under load F, linearised: kn = dF/d(delta) =
// (6 E*^2 R* F)^(1/3), E* = E / (2 (1 - nu^2)), R* = d/4.
double hertz_stiffness(const RigMaterial& m, double d_m, double load_n) {
  const double e_star = m.young_pa / (2.0 * (1.0 - m.poisson * m.poisson));
  return std::cbrt(6.0 * e_star * e_star * (d_m / 4.0) * load_n);
}

// The damping rate that gives restitution e to a contact of stiffness kn and effective mass meff
// (the seed's e = exp[-pi / (2 sqrt(kn/(meff gamma^2) - 1/4))] solved for gamma).
double gamma_for(double kn, double e, double meff) {
  const double l = std::log(e);
  return std::sqrt(kn / (meff * (std::numbers::pi * std::numbers::pi / (4.0 * l * l) + 0.25)));
}

// The seed box's contact keys in reduced units; the rig takes them instead of its SI keys when given.
constexpr std::array<const char*, 4> kReducedContactKeys{"contact.gamma_n", "contact.kn_g", "contact.kn_b", "contact.kn_w"};

// The rig's contacts with the stiffness in SI (N/m): the material's own (Hertz at the mean load per
// grain of the floor's layer, the bed's and the 218 g plate's weight shared out) up to
// kn_max_n_per_m, or kn_n_per_m when given. Softer than that, the bed's own vertical resonance under
// the plate falls into the drive's band and fluidizes it below f1 (docs/PHYSICS.md, the rig); real
// steel and glass are stiffer still, at a cost in dt. In reduced units kn = kn_SI t0^2 / m. e comes
// from the material (or e_g, e_b), gamma_n from kn and e, per contact.
ContactChoice read_rig_contacts(const toml::table& t, const Units& u, const RigMaterial& mat, double load_kg,
                                double grains_per_layer, std::vector<std::string>& notes) {
  for (const char* k : kReducedContactKeys) {
    if (scene_has(t, k)) {
      throw std::invalid_argument(std::string(k) + " and contact.kn_n_per_m both set the contact: give the rig's stiffness in "
                                  "SI (kn_n_per_m, with e_g and e_b) or the reduced-unit keys, not both");
    }
  }
  const double load_n = load_kg * 9.81 / grains_per_layer;
  const double kn_max = scene_value(t, "contact.kn_max_n_per_m", 2.1e5, 1.0, 1e12);
  const double kn_si = scene_has(t, "contact.kn_n_per_m")
                           ? scene_value(t, "contact.kn_n_per_m", 0.0, 1.0, 1e12)
                           : std::min(kn_max, hertz_stiffness(mat, u.d_m, load_n));
  ContactChoice c{};
  c.mu = scene_value(t, "contact.mu", 0.5, 0.0, 10.0);
  c.mu_w = scene_value(t, "contact.mu_w", c.mu, 0.0, 10.0);
  c.kt_over_kn = scene_value(t, "contact.kt_over_kn", 2.0 / 7.0, 0.0, 10.0);
  read_rolling(t, c);
  const double e_g = scene_value(t, "contact.e_g", mat.e, 1e-6, 1.0 - 1e-9);
  const double e_b = scene_value(t, "contact.e_b", e_g, 1e-6, 1.0 - 1e-9);
  const double kn = kn_si * u.t0_s * u.t0_s / u.m_kg;
  c.kn_g = c.kn_b = c.kn_w = kn;
  c.gamma_n = gamma_for(kn, e_g, 0.5);  // grain-grain and grain-vane
  c.gamma_w = gamma_for(kn, e_b, 1.0);  // grain-wall: the grain's own mass
  // The mean load per grain of the floor's layer, the weight of the bed and the plate shared out.
  const double overlap = load_n / kn_si / u.d_m;
  notes.push_back("contacts: kn = " + fmt(kn_si) + " N/m (Hertz at the mean load " + fmt(load_n) + " N: " +
                  fmt(hertz_stiffness(mat, u.d_m, load_n)) + ") = " + fmt(kn) + " m/t0^2; grain-grain e = " + fmt(e_g) +
                  " (gamma_n = " + fmt(c.gamma_n) + "/t0), grain-wall e = " + fmt(e_b) + " (gamma_n = " +
                  fmt(c.gamma_w) + "/t0); mean static overlap at the floor " + fmt(overlap) + " d");
  return c;
}

// The rig reads the reduced-unit keys of the seed's box only when one of them is given.
bool rig_reduced_contacts(const toml::table& t) {
  for (const char* k : kReducedContactKeys) {
    if (t.at_path(k)) return !t.at_path("contact.kn_n_per_m");
  }
  return false;
}

// The rig's vane as glued grains: a box of length x height x thickness, centred on the axis.
struct VaneShape {
  double length = 0, height = 0, thickness = 0, centre_z = 0;
  std::vector<Vec3> offsets;
};
VaneShape rig_vane_shape(const toml::table& t, const Units& u) {
  VaneShape v;
  v.length = u.length_from_si(scene_value(t, "rig.vane_length_m", 0.035, 0.0, 1.0));
  v.height = u.length_from_si(scene_value(t, "rig.vane_height_m", 0.015, 0.0, 1.0));
  v.thickness = u.length_from_si(scene_value(t, "rig.vane_thickness_m", 0.006, 0.0, 1.0));
  v.centre_z = u.length_from_si(scene_value(t, "rig.vane_center_height_m", 0.020, 0.0, 10.0));
  auto count_along = [](double len) { return std::max(1, static_cast<int>(std::ceil(len - 1.0 - 1e-9)) + 1); };
  const int nl = count_along(v.length), nh = count_along(v.height), nt = count_along(v.thickness);
  auto coord = [](int k, int cnt, double len) { return cnt == 1 ? 0.0 : -0.5 * (len - 1.0) + k * (len - 1.0) / (cnt - 1); };
  for (int a = 0; a < nl; ++a)
    for (int b = 0; b < nh; ++b)
      for (int k = 0; k < nt; ++k)
        v.offsets.push_back({coord(a, nl, v.length), coord(k, nt, v.thickness), coord(b, nh, v.height)});
  return v;
}

// Grains on a lattice inside the container, above the floor, outside the vane (when there is one).
// Returns the height of the top layer.
double fill_rig(System& sys, Rng& rng, const toml::table& t, std::size_t n, double radius_cyl, double slope,
                const VaneShape* vane) {
  const double spacing = scene_value(t, "rig.fill_spacing", 1.05, 1.0, 10.0);
  std::size_t placed = 0;
  double z_top = 0.0;
  const int nr = static_cast<int>(std::floor(radius_cyl / spacing)) + 1;
  for (int layer = 0; placed < n; ++layer) {
    const double z = 0.6 + spacing * layer;
    for (int iy = -nr; iy <= nr && placed < n; ++iy) {
      for (int ix = -nr; ix <= nr && placed < n; ++ix) {
        Vec3 p{ix * spacing + rng.symmetric(0.02), iy * spacing + rng.symmetric(0.02), z};
        const double rho = std::sqrt(p.x * p.x + p.y * p.y);
        if (rho > radius_cyl - 0.55) continue;
        if ((p.z - slope * rho) / std::sqrt(1.0 + slope * slope) < 0.55) continue;
        bool clash = false;
        if (vane) {
          for (const Vec3& o : vane->offsets) {
            if (norm2(p - Vec3{o.x, o.y, o.z + vane->centre_z}) < spacing * spacing) { clash = true; break; }
          }
        }
        if (clash) continue;
        sys.add_grain(p, {rng.symmetric(0.1), rng.symmetric(0.1), 0.0}, 0.5, 1.0);
        ++placed;
        z_top = std::max(z_top, z);
      }
    }
    if (layer > 100000) throw std::invalid_argument("container too small for the requested grains");
  }
  return z_top;
}

// The vane as a body turning freely about the axis under the motor torque (Plexiglas unless given).
void add_rig_vane(const toml::table& t, const VaneShape& shape, DemScene& s) {
  const Units& u = s.units;
  System& sys = *s.system;
  Body vane;
  vane.name = "vane";
  vane.offsets = shape.offsets;
  vane.ref = {0.0, 0.0, shape.centre_z};
  // Plexiglas box (1180 kg/m^3) unless given; the motor's rotor inertia can be added here.
  const double vol = scene_value(t, "rig.vane_length_m", 0.035, 0, 1) * scene_value(t, "rig.vane_height_m", 0.015, 0, 1) *
                     scene_value(t, "rig.vane_thickness_m", 0.006, 0, 1);
  const double mv = 1180.0 * vol;
  const double l_si = scene_value(t, "rig.vane_length_m", 0.035, 0, 1), w_si = scene_value(t, "rig.vane_thickness_m", 0.006, 0, 1);
  const double inertia_si = scene_value(t, "rig.vane_inertia_kg_m2", mv * (l_si * l_si + w_si * w_si) / 12.0, 1e-15, 1.0);
  vane.mass = u.mass_from_si(mv);
  vane.inertia_z = u.inertia_from_si(inertia_si);
  vane.free_rotation_z = true;
  vane.gravity = false;
  s.vane = sys.add_body(vane);
  const double tau3 = scene_value(t, "rig.torque_at_3v_nm", 6e-3, 0.0, 10.0);
  s.torque_per_volt = u.torque_from_si(tau3 / 3.0);
  sys.body(s.vane).external_torque = s.torque_per_volt * scene_value(t, "rig.motor_voltage_v", 0.0, -50.0, 50.0);
}

DemScene build_rig(const toml::table& t, std::uint64_t seed, int threads) {
  DemScene s;
  s.geometry = "rig";
  Rng rng(seed);
  const std::string material = scene_string(t, "material.name", "steel");
  const RigMaterial mat = rig_material(material);
  const double d_si = scene_value(t, "material.grain_diameter_m", 4e-3, 1e-5, 1.0);
  const double m_si = scene_value(t, "material.grain_mass_kg", mat.mass_kg, 1e-9, 1.0);
  s.units = Units::from_grain(d_si, m_si);
  const Units& u = s.units;
  const double radius_cyl = u.length_from_si(scene_value(t, "rig.cylinder_diameter_m", 0.090, 0.01, 10.0) / 2.0);
  const double h_min = scene_value(t, "rig.floor_min_height_m", 0.0285, 0.0, 10.0);
  const double h_max = scene_value(t, "rig.floor_max_height_m", 0.0475, 0.0, 10.0);
  // Conical floor, lowest on the axis: the container is h_max deep at the centre, h_min at the wall.
  const double slope = u.length_from_si(h_max - h_min) / radius_cyl;
  const auto n = static_cast<std::size_t>(scene_value(t, "rig.grains", 2600, 0, 1e8));
  const bool vane_on = scene_bool(t, "effects.vane", true);
  const bool top_on = scene_bool(t, "effects.top_plate", true);

  // Grains per layer at the floor: the cross-section over a random layer's area per grain (0.8 of the
  // hexagonal layer's sqrt(3)/2 d^2 each).
  const double per_layer = 0.8 * std::numbers::pi * radius_cyl * radius_cyl / (std::sqrt(3.0) / 2.0);
  const double load_kg = static_cast<double>(n) * m_si + (top_on ? scene_value(t, "rig.top_plate_mass_kg", 0.218, 1e-6, 100.0) : 0.0);
  const ContactChoice c = rig_reduced_contacts(t) ? read_contacts(t, s.notes)
                                                  : read_rig_contacts(t, u, mat, load_kg, per_layer, s.notes);
  SystemConfig cfg = read_config(t, c, true, false, threads, s.notes);
  // Seed units: dt etc. are in t0; allow SI for dt via dem.dt_s.
  if (scene_has(t, "dem.dt_s")) cfg.dt = u.time_from_si(scene_value(t, "dem.dt_s", 0.0, 1e-12, 1.0));
  s.system = std::make_unique<System>(cfg);
  System& sys = *s.system;

  const VaneShape vane = rig_vane_shape(t, u);
  const double vz = vane.centre_z, vh = vane.height;
  const double z_top = fill_rig(sys, rng, t, n, radius_cyl, slope, vane_on ? &vane : nullptr);
  sys.add_wall({WallShape::funnel, 0.0, 0.0, slope, true, -1, "conical floor"});
  sys.add_wall({WallShape::cylinder, 0.0, radius_cyl, 0.0, true, -1, "cylinder"});
  if (vane_on) add_rig_vane(t, vane, s);
  if (top_on) {
    Body top;
    top.name = "top plate";
    // Resting above the grains and above the vane (a shallow bed must not trap the plate on the vane).
    top.ref = {0.0, 0.0, std::max(z_top, vane_on ? vz + 0.5 * vh : 0.0) + 1.5};
    top.mass = u.mass_from_si(scene_value(t, "rig.top_plate_mass_kg", 0.218, 1e-6, 100.0));
    // Held while the grains fall into place, then lowered onto them (settle_and_start_drive): dropped
    // from above the lattice, the plate hits the bed at ~0.5 m/s, and on light grains that impact alone
    // passes the overlap watchdog's 0.1 d.
    top.free_translation = {false, false, false};
    s.top = sys.add_body(top);
    s.top_lowered_on_settling = true;
    s.top_clearance = scene_value(t, "rig.top_plate_drop_m", 2e-4, 0.0, 0.1) / d_si;
    s.top_above = vane_on ? vz + 0.5 * vh : 0.0;
    sys.add_wall({WallShape::ceiling, 0.0, 0.0, 0.0, false, s.top, "top plate"});
  }
  s.drive_amplitude = u.length_from_si(scene_value(t, "drive.amplitude_m", 2.6e-5, 0.0, 0.1));
  s.drive_frequency = u.frequency_from_si(scene_value(t, "drive.frequency_hz", 100.0, 0.0, 1e5));
  // [run] and [observables] times are in seconds for the rig.
  read_run(t, s, cfg.dt, u.t0_s);
  s.notes.push_back("rig: " + std::to_string(n) + " grains of " + material + ", d = " + fmt(d_si) + " m, m = " +
                    fmt(m_si) + " kg, t0 = " + fmt(u.t0_s) + " s, dt = " + fmt(cfg.dt) + " t0 = " +
                    fmt(u.time_to_si(cfg.dt)) + " s, vane of " + std::to_string(vane.offsets.size()) + " grains");
  return s;
}

}  // namespace

const std::vector<std::string>& known_observables() {
  static const std::vector<std::string> k = {"probe", "top_plate", "vane", "coordination", "energies", "dissipation",
                                             "ledger", "overlap"};
  return k;
}

DemScene build_dem_scene(const toml::table& t, std::uint64_t seed, int threads) {
  const std::string geometry = scene_string(t, "dem.geometry", "seed_box");
  DemScene s;
  if (geometry == "seed_box") s = build_seed_box(t, seed, threads);
  else if (geometry == "rig") s = build_rig(t, seed, threads);
  else throw std::invalid_argument("dem.geometry = '" + geometry + "': use \"seed_box\" or \"rig\"");
  s.name = scene_string(t, "scene.name", "dem");
  s.system->finalize();
  return s;
}

namespace {

// Runs with the drive off until simulated time t.
void settle_until(System& sys, double t) {
  if (sys.time() >= t) return;
  sys.set_drive(0.0, 0.0);
  sys.run(static_cast<std::uint64_t>(std::ceil((t - sys.time()) / sys.config().dt)));
}

// Puts the held top plate just above the highest grain (and the vane) and lets it go.
void lower_top_plate(DemScene& s) {
  System& sys = *s.system;
  double z = s.top_above;
  const auto pos = sys.positions();
  const auto radius = sys.radii();
  for (std::size_t i = 0; i < sys.grain_count(); ++i) z = std::max(z, pos[i].z + radius[i]);
  Vec3 ref = sys.body(s.top).ref;
  ref.z = z + s.top_clearance;
  sys.place_body(s.top, ref, {}, {false, false, true});
  s.top_lowered_on_settling = false;
}

}  // namespace

void settle_and_start_drive(DemScene& s) {
  System& sys = *s.system;
  if (s.top_lowered_on_settling) {
    // The grains settle for the first half with the plate held, the plate on them for the second.
    settle_until(sys, 0.5 * s.settle_time);
    lower_top_plate(s);
  }
  settle_until(sys, s.settle_time);
  sys.set_drive(s.drive_amplitude, s.drive_frequency);
}

}  // namespace rheovane::dem
