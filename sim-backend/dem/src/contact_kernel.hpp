#pragma once
// The contact law for one touching pair (or grain and wall), written once and instantiated per effect
// set, and the grain-wall contact geometry. Internal header.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "rheovane/dem/contact_law.hpp"
#include "rheovane/dem/geometry.hpp"
#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem::detail {

struct ContactOut {
  Vec3 force{};      // on i
  Vec3 tor{};        // torque on i is -radius_i * tor, on j -radius_j * tor
  Vec3 roll{};       // rolling-resistance torque: on i, and its opposite on j
  double dissipated = 0.0;  // energy lost this step (dashpot power * dt + Coulomb slip + rolling)
};

// A contact's rolling-resistance inputs: the relative spin w_i - w_j, the lever mu_r R* (R* the
// effective radius) and the viscous core's coefficient (see HookeHistory's operator()).
struct RollIn {
  Vec3 spin{};
  double arm = 0.0, visc = 0.0;
};

// The viscous core of the rolling resistance is this fraction of the coefficient I*/dt that would stop
// a contact's relative spin in one step: a sphere touches at most 12 others, so even 12 such contacts
// together cannot reverse a grain's spin within a step (explicit damping stays monotone).
inline constexpr double kRollCoreFraction = 1.0 / 12.0;

// The contact law as an evaluator type (in the manner of HOOMD's pair evaluators): it owns its
// parameters and packs them into kParams numbers per pair class, which the batched force loop gathers
// into lanes without naming them, so a different law only changes this type. HookeHistory is the
// seed's model: a linear spring-dashpot normal force at the half-step velocity, and with Friction the
// tangential spring with history, projected onto the tangent plane and capped at mu |F_n| (exactly the
// LAMMPS gran/hooke/history arithmetic with gamma_t = 0).
struct HookeHistory {
  static constexpr std::size_t kParams = 4;
  using Packed = std::array<double, kParams>;
  double kn, kt, gamma_n, mu;

  static Packed pack(const ContactParams& p) { return {p.kn, p.kt, p.gamma_n, p.mu}; }
  // Lane k of the packed parameter columns (param[q][k] is parameter q of entry k).
  static HookeHistory lane(const double* const* param, std::size_t k) {
    return {param[0][k], param[1][k], param[2][k], param[3][k]};
  }
  static HookeHistory of(const ContactParams& p) { return {p.kn, p.kt, p.gamma_n, p.mu}; }
  // Spring energy held in a tangential history (lost when the contact breaks).
  double history_energy(const Vec3& h) const { return 0.5 * kt * (h.x * h.x + h.y * h.y + h.z * h.z); }

  // d = x_i - x_j (minimum image), vr = v_i - v_j, ws = r_i w_i + r_j w_j; sh the history (updated);
  // ro the rolling resistance's inputs (read only with Rolling).
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  [[gnu::always_inline]] ContactOut operator()(const Vec3& d, double rsq, double radsum, const Vec3& vr,
                                               const Vec3& ws, double meff, double dt, Vec3& sh,
                                               const RollIn& ro) const;
};

// The law the engine runs (one evaluator per build; the batch has a column per packed parameter).
using ContactLaw = HookeHistory;

// Rolling resistance, Ai et al. (Powder Technol. 206, 269 (2011)) model A as LIGGGHTS's
// rolling_friction cdt: a torque mu_r R* |F_n| against the relative rolling spin (the relative spin
// without its twist about the normal), on i and, opposite, on j. Where that torque would reverse the
// spin within a step (the model's known chatter at rest) a viscous core takes over, visc * spin, with
// visc a fraction of I*/dt (kRollCoreFraction). No history: nothing is stored, so nothing is lost
// when the contact breaks; the work it does is dissipated (ledger).
template <bool Ledger>
[[gnu::always_inline]] inline Vec3 rolling_torque(const Vec3& d, double rsqinv, double fn_abs, const RollIn& ro,
                                                  double dt, double& dissipated) {
  const double twist = (ro.spin.x * d.x + ro.spin.y * d.y + ro.spin.z * d.z) * rsqinv;
  const Vec3 roll{ro.spin.x - twist * d.x, ro.spin.y - twist * d.y, ro.spin.z - twist * d.z};
  const double roll2 = roll.x * roll.x + roll.y * roll.y + roll.z * roll.z;
  const double m_max = ro.arm * fn_abs;
  // A select, as the Coulomb cap: a resting contact (roll2 = 0) takes the core and gives +0 torque.
  const double scale = ro.visc * ro.visc * roll2 > m_max * m_max ? m_max / std::sqrt(roll2) : ro.visc;
  if constexpr (Ledger) dissipated += scale * roll2 * dt;
  return {-scale * roll.x, -scale * roll.y, -scale * roll.z};
}

template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
[[gnu::always_inline]] inline ContactOut HookeHistory::operator()(const Vec3& d, double rsq, double radsum,
                                                                  const Vec3& vr, const Vec3& ws, double meff,
                                                                  double dt, Vec3& sh, const RollIn& ro) const {
  const HookeHistory& p = *this;
  ContactOut out;
  const double r = std::sqrt(rsq);
  const double rinv = 1.0 / r;
  const double rsqinv = rinv * rinv;
  const double vnnr = vr.x * d.x + vr.y * d.y + vr.z * d.z;
  const double damp = meff * p.gamma_n * vnnr * rsqinv;
  const double ccel = p.kn * (radsum - r) * rinv - damp;
  out.force = {d.x * ccel, d.y * ccel, d.z * ccel};
  if constexpr (Ledger) out.dissipated = damp * vnnr * dt;
  if constexpr (Friction) {
    const double vn_scale = vnnr * rsqinv;
    Vec3 vtr{vr.x - d.x * vn_scale, vr.y - d.y * vn_scale, vr.z - d.z * vn_scale};
    if constexpr (Rotation) {
      const Vec3 wr{ws.x * rinv, ws.y * rinv, ws.z * rinv};
      vtr.x -= d.z * wr.y - d.y * wr.z;
      vtr.y -= d.x * wr.z - d.z * wr.x;
      vtr.z -= d.y * wr.x - d.x * wr.y;
    }
    Vec3 s_old{};
    if constexpr (Ledger) s_old = sh;
    sh.x += vtr.x * dt;
    sh.y += vtr.y * dt;
    sh.z += vtr.z * dt;
    const double rsht = (sh.x * d.x + sh.y * d.y + sh.z * d.z) * rsqinv;
    sh.x -= rsht * d.x;
    sh.y -= rsht * d.y;
    sh.z -= rsht * d.z;
    Vec3 fs{-p.kt * sh.x, -p.kt * sh.y, -p.kt * sh.z};
    const double fs2 = fs.x * fs.x + fs.y * fs.y + fs.z * fs.z;
    const double fn_abs = std::fabs(ccel * r);
    const double fn = p.mu * fn_abs;
    // A select, not a branch, so the batched loop vectorises; scaling by exactly 1.0 keeps every bit
    // of a sticking contact (an unused lane's division by a zero fs2 is discarded).
    const double scale = fs2 > fn * fn ? fn / std::sqrt(fs2) : 1.0;
    sh.x *= scale; sh.y *= scale; sh.z *= scale;
    fs.x *= scale; fs.y *= scale; fs.z *= scale;
    if constexpr (Ledger) {
      // Work the relative motion did against the tangential force, minus what the spring kept:
      // Coulomb slip (and the tangent-plane projection) shows up here.
      // Trapezoid in the force (old spring + new, capped spring): a sticking contact stores what it is
      // given, so only slip and the projection count as dissipated.
      const double work = 0.5 * p.kt * ((sh.x + s_old.x) * vtr.x + (sh.y + s_old.y) * vtr.y + (sh.z + s_old.z) * vtr.z) * dt;
      const double stored = 0.5 * p.kt * (sh.x * sh.x + sh.y * sh.y + sh.z * sh.z - s_old.x * s_old.x -
                                          s_old.y * s_old.y - s_old.z * s_old.z);
      out.dissipated += work - stored;
    }
    out.force.x += fs.x;
    out.force.y += fs.y;
    out.force.z += fs.z;
    if constexpr (Rotation) {
      out.tor = {rinv * (d.y * fs.z - d.z * fs.y), rinv * (d.z * fs.x - d.x * fs.z), rinv * (d.x * fs.y - d.y * fs.x)};
    }
    if constexpr (Rotation && Rolling) out.roll = rolling_torque<Ledger>(d, rsqinv, fn_abs, ro, dt, out.dissipated);
  }
  return out;
}

// Nearest point of a wall: d = centre - wall point (along the wall normal n pointing into the grain's
// side), h the signed distance; true when touching. A centre on or behind the surface keeps a usable
// direction (|d| floored at 1e-9 radius); the overlap watchdog stops such a run. The normal (two
// divisions for the curved walls) is formed only for a touching grain: most candidates are not.
inline bool wall_contact_vector(const Wall& w, double zw, const Vec3& p, double radius, Vec3& d, double& h) {
  double rho = 0.0, c = 1.0;
  switch (w.shape) {
    case WallShape::floor: h = p.z - zw; break;
    case WallShape::ceiling: h = zw - p.z; break;
    case WallShape::cylinder:
      rho = std::sqrt(p.x * p.x + p.y * p.y);
      h = w.radius - rho;
      break;
    case WallShape::funnel:
      rho = std::sqrt(p.x * p.x + p.y * p.y);
      c = 1.0 / std::sqrt(1.0 + w.slope * w.slope);
      h = (p.z - zw - w.slope * rho) * c;
      break;
  }
  if (h >= radius) return false;
  Vec3 n{0.0, 0.0, 1.0};
  switch (w.shape) {
    case WallShape::floor: break;
    case WallShape::ceiling: n = {0.0, 0.0, -1.0}; break;
    case WallShape::cylinder: n = rho > 0.0 ? Vec3{-p.x / rho, -p.y / rho, 0.0} : Vec3{-1.0, 0.0, 0.0}; break;
    case WallShape::funnel: {
      const double ux = rho > 0.0 ? p.x / rho : 1.0, uy = rho > 0.0 ? p.y / rho : 0.0;
      n = {-w.slope * c * ux, -w.slope * c * uy, c};
      break;
    }
  }
  const double len = std::max(h, 1e-9 * radius);
  d = {n.x * len, n.y * len, n.z * len};
  return true;
}

}  // namespace rheovane::dem::detail
