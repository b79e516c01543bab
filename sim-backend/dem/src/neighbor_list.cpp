#include "rheovane/dem/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include "rheovane/dem/refusal.hpp"

namespace rheovane::dem {
namespace {

// Forward half of the 27-cell stencil (each unordered pair of distinct cells visited once), in this
// order: (1,0,0); (-1..1, 1, 0); (-1..1, -1, 1); (-1..1, 0, 1); (-1..1, 1, 1) as (dx, dy, dz). Built
// as runs of consecutive cells below: at most 2 per (dy, dz) row when x wraps.

// Nearest image by rounding with the 1.5 * 2^52 trick (no libm call). It rounds halves to even, not
// away from zero, but a pair exactly half a period apart is far beyond the cutoff (the period holds at
// least 3 cells), so every kept pair gets the same image as before.
constexpr double kRound = 6755399441055744.0;

// A part's rows are written branch-free into slots sized for the worst row, then trimmed: the part is
// opened with room for rows [first, last), given more room before a row that might not fit, and
// closed at m slots. These are shared by the scalar and the eight-lane build.
std::size_t open_part(NeighborList::RowPart& part, std::size_t first, std::size_t last, std::size_t row_max) {
  part.first = first;
  part.last = last;
  part.error.clear();
  part.row_len.resize(last - first);
  const std::size_t cap = std::max<std::size_t>(part.partner.size(), 8 * (last - first) + row_max);
  part.partner.resize(cap);
  part.image_x.resize(cap);
  part.image_y.resize(cap);
  return cap;
}

void make_room(NeighborList::RowPart& part, std::size_t& cap, std::size_t m, std::size_t row_max) {
  if (m + row_max <= cap) return;
  cap = 2 * cap + row_max;
  part.partner.resize(cap);
  part.image_x.resize(cap);
  part.image_y.resize(cap);
}

void close_part(NeighborList::RowPart& part, std::size_t m) {
  part.partner.resize(m);
  part.image_x.resize(m);
  part.image_y.resize(m);
}

std::string drift_error(std::uint32_t i) {
  return "atom " + std::to_string(i) + " drifted more than 30000 periods from a neighbour" +
         ": restart the run from wrapped positions";
}

}  // namespace

std::size_t NeighborList::bytes() const {
  return row_start.capacity() * 4 + partner.capacity() * 4 + image_x.capacity() * 2 + image_y.capacity() * 2 +
         shear.capacity() * sizeof(Vec3) + held.capacity() + cell_of_.capacity() * 4 + cell_start_.capacity() * 4 +
         cell_atoms_.capacity() * 4 + pos_in_cell_.capacity() * 4 + hist_start_.capacity() * 4 +
         hist_partner_.capacity() * 4 + hist_shear_.capacity() * sizeof(Vec3) + scratch_.capacity() * 4 + stencil_.capacity() * 4 +
         (cell_x_.capacity() + cell_y_.capacity() + cell_z_.capacity() + cell_r_.capacity()) * sizeof(double) +
         cell_body_.capacity() * 4;
}

std::size_t NeighborList::bytes(const RowPart& p) {
  return (p.partner.capacity() + p.row_len.capacity()) * 4 + (p.image_x.capacity() + p.image_y.capacity()) * 2;
}

void NeighborList::bin(std::span<const Vec3> pos, const BoxSpec& box, double cutoff) {
  const std::size_t n = pos.size();
  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                  std::numeric_limits<double>::max()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (const Vec3& p : pos) {
    lo[0] = std::min(lo[0], p.x); hi[0] = std::max(hi[0], p.x);
    lo[1] = std::min(lo[1], p.y); hi[1] = std::max(hi[1], p.y);
    lo[2] = std::min(lo[2], p.z); hi[2] = std::max(hi[2], p.z);
  }
  if (n == 0) lo[0] = lo[1] = lo[2] = hi[0] = hi[1] = hi[2] = 0.0;
  // Cap the grid so that one runaway atom cannot allocate an enormous, empty grid.
  const double max_cells_per_dim = 4096.0;
  auto cells_along = [&](bool periodic, double period, double extent, const char* axis) -> std::size_t {
    if (periodic) {
      const auto c = static_cast<std::size_t>(std::floor(period / cutoff));
      if (c < 3) {
        throw DemRefusal(std::string("periodic length in ") + axis + " (" + std::to_string(period) +
                         ") holds fewer than 3 neighbour cells of " + std::to_string(cutoff) +
                         " (diameter + skin): enlarge the box or reduce the skin");
      }
      return std::min<std::size_t>(c, static_cast<std::size_t>(max_cells_per_dim));
    }
    return std::max<std::size_t>(1, static_cast<std::size_t>(std::min(std::floor(extent / cutoff), max_cells_per_dim)));
  };
  nx_ = cells_along(box.periodic_x, box.lx, hi[0] - lo[0], "x");
  ny_ = cells_along(box.periodic_y, box.ly, hi[1] - lo[1], "y");
  nz_ = cells_along(false, 0.0, hi[2] - lo[2], "z");
  while (nx_ * ny_ * nz_ > 8 * n + 64 && nz_ > 1) nz_ = (nz_ + 1) / 2;  // sparse: fewer, larger z cells
  x0_ = box.periodic_x ? 0.0 : lo[0];
  y0_ = box.periodic_y ? 0.0 : lo[1];
  z0_ = lo[2];
  cx_ = box.periodic_x ? box.lx / static_cast<double>(nx_) : std::max(cutoff, (hi[0] - lo[0]) / static_cast<double>(nx_));
  cy_ = box.periodic_y ? box.ly / static_cast<double>(ny_) : std::max(cutoff, (hi[1] - lo[1]) / static_cast<double>(ny_));
  cz_ = std::max(cutoff, (hi[2] - lo[2]) / static_cast<double>(nz_));
  cell_count_ = nx_ * ny_ * nz_;

  cell_of_.resize(n);
  auto index_along = [](double coord, double origin, double size, std::size_t count, bool periodic, double period) {
    double c = coord - origin;
    if (periodic) c -= period * std::floor(c / period);
    auto k = static_cast<long long>(c / size);
    if (k < 0) k = 0;
    if (k >= static_cast<long long>(count)) k = static_cast<long long>(count) - 1;
    return static_cast<std::size_t>(k);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t ix = index_along(pos[i].x, x0_, cx_, nx_, box.periodic_x, box.lx);
    const std::size_t iy = index_along(pos[i].y, y0_, cy_, ny_, box.periodic_y, box.ly);
    const std::size_t iz = index_along(pos[i].z, z0_, cz_, nz_, false, 0.0);
    cell_of_[i] = static_cast<std::uint32_t>((iz * ny_ + iy) * nx_ + ix);
  }
  // Counting sort of atoms into cells (stable, so atoms keep index order inside a cell).
  cell_start_.assign(cell_count_ + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++cell_start_[cell_of_[i] + 1];
  for (std::size_t c = 0; c < cell_count_; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_atoms_.resize(n);
  pos_in_cell_.resize(n);
  scratch_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t slot = scratch_[cell_of_[i]]++;
    cell_atoms_[slot] = static_cast<std::uint32_t>(i);
    pos_in_cell_[i] = slot;
  }
}

void NeighborList::stash_history(std::size_t n, std::span<const std::uint32_t> renumber) {
  hist_start_.assign(n + 1, 0);
  const std::size_t old_rows = row_start.empty() ? 0 : row_start.size() - 1;
  auto mapped = [&](std::uint32_t a) { return renumber.empty() ? a : renumber[a]; };
  for (std::size_t i = 0; i < old_rows; ++i) {
    for (std::uint32_t s = row_start[i]; s < row_start[i + 1]; ++s) {
      const Vec3& h = shear[s];
      if (h.x == 0.0 && h.y == 0.0 && h.z == 0.0) continue;
      const std::uint32_t a = mapped(static_cast<std::uint32_t>(i)), b = mapped(partner[s]);
      ++hist_start_[std::min(a, b) + 1];
    }
  }
  for (std::size_t i = 0; i < n; ++i) hist_start_[i + 1] += hist_start_[i];
  hist_partner_.resize(hist_start_[n]);
  hist_shear_.resize(hist_start_[n]);
  scratch_.assign(hist_start_.begin(), hist_start_.end() - 1);
  for (std::size_t i = 0; i < old_rows; ++i) {
    for (std::uint32_t s = row_start[i]; s < row_start[i + 1]; ++s) {
      const Vec3& h = shear[s];
      if (h.x == 0.0 && h.y == 0.0 && h.z == 0.0) continue;
      const std::uint32_t a = mapped(static_cast<std::uint32_t>(i)), b = mapped(partner[s]);
      // Stored oriented lower -> higher index: the shear of the pair (b, a) is minus that of (a, b).
      const std::uint32_t k = scratch_[std::min(a, b)]++;
      hist_partner_[k] = std::max(a, b);
      hist_shear_[k] = a < b ? h : Vec3{-h.x, -h.y, -h.z};
    }
  }
}

// Each stashed contact into its slot of the new list: the pair (a < b) is listed once, in row a with
// partner b (its shear as stored) or in row b with partner a (the opposite). Driven by the contacts,
// which a dilute bed has far fewer of than slots; a pair no longer listed loses its history, as LAMMPS.
void NeighborList::restore_history() {
  const std::size_t n = row_start.size() - 1;
  auto find = [this](std::uint32_t row, std::uint32_t j) {
    for (std::uint32_t s = row_start[row]; s < row_start[row + 1]; ++s) {
      if (partner[s] == j) return s;
    }
    return std::numeric_limits<std::uint32_t>::max();
  };
  for (std::uint32_t a = 0; a < n; ++a) {
    for (std::uint32_t k = hist_start_[a]; k < hist_start_[a + 1]; ++k) {
      const std::uint32_t b = hist_partner_[k];
      const Vec3& h = hist_shear_[k];
      std::uint32_t s = find(a, b);
      Vec3 oriented = h;
      if (s == std::numeric_limits<std::uint32_t>::max()) {
        s = find(b, a);
        if (s == std::numeric_limits<std::uint32_t>::max()) continue;
        oriented = Vec3{-h.x, -h.y, -h.z};
      }
      shear[s] = oriented;
      held[s] = 1;  // only non-zero histories are stashed
    }
  }
}

void NeighborList::prepare(std::span<const Vec3> pos, std::span<const double> radius,
                           std::span<const std::int32_t> body, const BoxSpec& box, double skin, bool keep_history,
                           std::span<const std::uint32_t> renumber) {
  const std::size_t n = pos.size();
  double rmax = 0.0;
  for (double r : radius) rmax = std::max(rmax, r);
  const double cutoff = 2.0 * rmax + skin;
  keep_history_ = keep_history;
  if (keep_history) stash_history(n, renumber);
  bin(pos, box, cutoff);
  if (avx512) copy_in_cell_order(pos, radius, body);
  pos_ = pos;
  radius_ = radius;
  body_ = body;
  skin_ = skin;
  period_x = box.periodic_x ? box.lx : 0.0;
  period_y = box.periodic_y ? box.ly : 0.0;
  const auto nx = static_cast<long long>(nx_), ny = static_cast<long long>(ny_), nz = static_cast<long long>(nz_);
  // Forward stencil of every cell as runs of consecutive cells (cells are numbered x fastest, so the
  // three cells of one (dy, dz) row are adjacent unless x wraps): the atoms of a run are contiguous in
  // cell_atoms_, and one loop over them replaces three short ones whose trip counts the branch
  // predictor cannot guess. Runs keep the stencil order above, so rows list partners as before. Per cell:
  // kRuns pairs [first cell, last cell + 1), empty where the stencil leaves a non-periodic side.
  stencil_.assign(cell_count_ * kRuns * 2, 0);
  std::size_t max_occ = 0;
  for (std::size_t c = 0; c < cell_count_; ++c) {
    max_occ = std::max<std::size_t>(max_occ, cell_start_[c + 1] - cell_start_[c]);
    const auto ix = static_cast<long long>(c % nx_), iy = static_cast<long long>((c / nx_) % ny_),
               iz = static_cast<long long>(c / (nx_ * ny_));
    std::int32_t* const out = stencil_.data() + c * kRuns * 2;
    int r = 0;
    // The five (dy, dz) rows of the forward half, and the x offsets each takes: (0, 0) only +1 (the
    // cell itself is handled separately, atoms after i), the others -1..+1.
    constexpr int kRows[5][2] = {{0, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};
    for (int row = 0; row < 5; ++row) {
      long long jy = iy + kRows[row][0];
      const long long jz = iz + kRows[row][1];
      if (jz < 0 || jz >= nz) continue;
      if (box.periodic_y) jy = (jy + ny) % ny; else if (jy < 0 || jy >= ny) continue;
      const long long base = (jz * ny + jy) * nx;
      // x offsets in order; consecutive in-range cells merge into one run.
      long long run_first = -1, run_last = -1;
      for (int dx = row == 0 ? 1 : -1; dx <= 1; ++dx) {
        long long jx = ix + dx;
        if (box.periodic_x) jx = (jx + nx) % nx; else if (jx < 0 || jx >= nx) continue;
        if (run_first >= 0 && jx == run_last + 1) {
          run_last = jx;
          continue;
        }
        if (run_first >= 0) {
          out[2 * r] = static_cast<std::int32_t>(base + run_first);
          out[2 * r + 1] = static_cast<std::int32_t>(base + run_last + 1);
          ++r;
        }
        run_first = run_last = jx;
      }
      if (run_first >= 0) {
        out[2 * r] = static_cast<std::int32_t>(base + run_first);
        out[2 * r + 1] = static_cast<std::int32_t>(base + run_last + 1);
        ++r;
      }
    }
  }
  max_occ_ = max_occ;
}

void NeighborList::copy_in_cell_order(std::span<const Vec3> pos, std::span<const double> radius,
                                      std::span<const std::int32_t> body) {
  const std::size_t n = cell_atoms_.size();
  cell_x_.resize(n);
  cell_y_.resize(n);
  cell_z_.resize(n);
  cell_r_.resize(n);
  cell_body_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t a = cell_atoms_[k];
    cell_x_[k] = pos[a].x;
    cell_y_[k] = pos[a].y;
    cell_z_[k] = pos[a].z;
    cell_r_[k] = radius[a];
    cell_body_[k] = body[a];
  }
}

void NeighborList::build_rows(std::size_t first, std::size_t last, RowPart& part) const {
#if defined(__x86_64__) && defined(__GNUC__)
  if (avx512) return build_rows_avx512(first, last, part);
#endif
  const std::span<const Vec3> pos = pos_;
  const std::span<const double> radius = radius_;
  const std::span<const std::int32_t> body = body_;
  const double skin = skin_;
  // A non-periodic axis has inv = 0, so its image count comes out 0 without a branch.
  const double lx = period_x, ly = period_y;
  const double inv_lx = lx > 0.0 ? 1.0 / lx : 0.0, inv_ly = ly > 0.0 ? 1.0 / ly : 0.0;
  const std::size_t row_max = 14 * max_occ_;  // the worst row: 14 cells
  std::size_t cap = open_part(part, first, last, row_max);
  std::size_t m = 0;
  bool far = false;
  for (std::size_t ii = first; ii < last; ++ii) {
    const auto i = static_cast<std::uint32_t>(ii);
    make_room(part, cap, m, row_max);
    std::uint32_t* const pj = part.partner.data();
    std::int16_t* const pix = part.image_x.data();
    std::int16_t* const piy = part.image_y.data();
    const std::size_t row_begin = m;
    const Vec3 xi = pos[i];
    const double ri = radius[i] + skin;
    const std::int32_t bi = body[i];
    auto consider = [&](std::uint32_t j) {
      double dx = xi.x - pos[j].x, dy = xi.y - pos[j].y;
      const double dz = xi.z - pos[j].z;
      const double ux = dx * inv_lx + kRound, uy = dy * inv_ly + kRound;
      const double kx = -(ux - kRound), ky = -(uy - kRound);
      dx += kx * lx;
      dy += ky * ly;
      const double reach = ri + radius[j];
      // Glued grains of one body never interact.
      const bool keep = (dx * dx + dy * dy + dz * dz < reach * reach) & !((bi >= 0) & (bi == body[j]));
      far |= keep & ((std::fabs(kx) > 30000.0) | (std::fabs(ky) > 30000.0));
      pj[m] = j;
      pix[m] = static_cast<std::int16_t>(std::max(-32000.0, std::min(32000.0, kx)));
      piy[m] = static_cast<std::int16_t>(std::max(-32000.0, std::min(32000.0, ky)));
      m += keep ? 1u : 0u;
    };
    const std::uint32_t c = cell_of_[i];
    // Same cell: the atoms after i in the cell's list; then the forward runs of cells.
    for (std::uint32_t k = pos_in_cell_[i] + 1; k < cell_start_[c + 1]; ++k) consider(cell_atoms_[k]);
    const std::int32_t* const st = stencil_.data() + static_cast<std::size_t>(c) * kRuns * 2;
    for (int r = 0; r < kRuns; ++r) {
      const std::uint32_t k_end = cell_start_[static_cast<std::uint32_t>(st[2 * r + 1])];
      for (std::uint32_t k = cell_start_[static_cast<std::uint32_t>(st[2 * r])]; k < k_end; ++k) consider(cell_atoms_[k]);
    }
    if (far) {
      part.error = drift_error(i);
      return;
    }
    part.row_len[ii - first] = static_cast<std::uint32_t>(m - row_begin);
  }
  close_part(part, m);
}

#if defined(__x86_64__) && defined(__GNUC__)
namespace {

#define RHEOVANE_AVX512 gnu::target("avx512f,avx512vl"), gnu::optimize("fp-contract=off")

// One row's candidate check, eight candidates at a time (see build_rows_avx512). A struct, not a
// lambda: a lambda does not take its enclosing function's target, and its intrinsics would not build.
struct RowCheck8 {
  static constexpr std::uint32_t kLanes = 8;
  const double *cx, *cy, *cz, *cr;      // candidates in cell order
  const std::int32_t* cbody;
  const std::uint32_t* catom;
  __m512d xi, yi, zi, ri;               // the row atom (ri: its radius + skin)
  __m512d lx, ly, inv_lx, inv_ly;
  std::int32_t bi;                       // the row atom's body (-1: none)
  std::uint32_t* pj;                     // the row's slots, from m on
  std::int16_t *pix, *piy;
  std::size_t m = 0;
  __mmask8 far = 0;

  [[RHEOVANE_AVX512]] static __m512d negate(__m512d v) {
    return _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(v), _mm512_castpd_si512(_mm512_set1_pd(-0.0))));
  }
  [[RHEOVANE_AVX512]] static __m512d magnitude(__m512d v) {
    return _mm512_castsi512_pd(_mm512_and_si512(_mm512_castpd_si512(v), _mm512_set1_epi64(0x7fffffffffffffffLL)));
  }
  // The scalar std::max(-32000, std::min(32000, k)), truncated: min_pd(a, b) is a < b ? a : b.
  [[RHEOVANE_AVX512]] static __m256i image(__m512d k) {
    return _mm512_cvttpd_epi32(_mm512_max_pd(_mm512_min_pd(k, _mm512_set1_pd(32000.0)), _mm512_set1_pd(-32000.0)));
  }

  // Candidates [k, k_end) of the cell-ordered arrays; the kept ones appended at m in candidate order.
  [[RHEOVANE_AVX512]] void run(std::uint32_t k, std::uint32_t k_end) {
    const __m512d round = _mm512_set1_pd(kRound);
    for (; k < k_end; k += kLanes) {
      const std::uint32_t left = k_end - k;
      const auto lanes = static_cast<__mmask8>(left >= kLanes ? 0xFFu : (1u << left) - 1u);
      __m512d dx = _mm512_sub_pd(xi, _mm512_maskz_loadu_pd(lanes, cx + k));
      __m512d dy = _mm512_sub_pd(yi, _mm512_maskz_loadu_pd(lanes, cy + k));
      const __m512d dz = _mm512_sub_pd(zi, _mm512_maskz_loadu_pd(lanes, cz + k));
      const __m512d kx = negate(_mm512_sub_pd(_mm512_add_pd(_mm512_mul_pd(dx, inv_lx), round), round));
      const __m512d ky = negate(_mm512_sub_pd(_mm512_add_pd(_mm512_mul_pd(dy, inv_ly), round), round));
      dx = _mm512_add_pd(dx, _mm512_mul_pd(kx, lx));
      dy = _mm512_add_pd(dy, _mm512_mul_pd(ky, ly));
      const __m512d reach = _mm512_add_pd(ri, _mm512_maskz_loadu_pd(lanes, cr + k));
      const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
      __mmask8 keep = _mm512_mask_cmp_pd_mask(lanes, d2, _mm512_mul_pd(reach, reach), _CMP_LT_OQ);
      // Glued grains of one body never interact.
      if (bi >= 0) {
        keep &= _mm256_mask_cmpneq_epi32_mask(lanes, _mm256_set1_epi32(bi), _mm256_maskz_loadu_epi32(lanes, cbody + k));
      }
      const __m512d far_count = _mm512_set1_pd(30000.0);
      const __mmask8 far_x = _mm512_cmp_pd_mask(magnitude(kx), far_count, _CMP_GT_OQ);
      const __mmask8 far_y = _mm512_cmp_pd_mask(magnitude(ky), far_count, _CMP_GT_OQ);
      far = static_cast<__mmask8>(far | (keep & (far_x | far_y)));
      const __m256i atoms = _mm256_maskz_loadu_epi32(lanes, catom + k);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(pj + m), _mm256_maskz_compress_epi32(keep, atoms));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(pix + m), _mm256_cvtepi32_epi16(_mm256_maskz_compress_epi32(keep, image(kx))));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(piy + m), _mm256_cvtepi32_epi16(_mm256_maskz_compress_epi32(keep, image(ky))));
      m += static_cast<std::size_t>(__builtin_popcount(keep));
    }
  }
};

}  // namespace

// build_rows, eight candidates at a time: a run of cells is a contiguous range of the cell-ordered
// copies, so the candidates load as vectors; the kept ones are compressed into the row in candidate
// order. The same multiplications and additions as the scalar consider(), lane by lane, and no FMA
// (fp-contract=off: AVX-512 implies FMA, which GCC would contract into), so every image, distance
// and verdict is the scalar loop's, bit for bit.
[[RHEOVANE_AVX512]] void NeighborList::build_rows_avx512(std::size_t first, std::size_t last, RowPart& part) const {
  const double px = period_x, py = period_y;
  RowCheck8 rc{cell_x_.data(), cell_y_.data(), cell_z_.data(), cell_r_.data(), cell_body_.data(), cell_atoms_.data(),
               {}, {}, {}, {}, _mm512_set1_pd(px), _mm512_set1_pd(py),
               _mm512_set1_pd(px > 0.0 ? 1.0 / px : 0.0), _mm512_set1_pd(py > 0.0 ? 1.0 / py : 0.0),
               -1, nullptr, nullptr, nullptr};
  // A vector store may write up to kLanes slots past a row's last kept one.
  const std::size_t row_max = 14 * max_occ_ + RowCheck8::kLanes;
  std::size_t cap = open_part(part, first, last, row_max);
  for (std::size_t ii = first; ii < last; ++ii) {
    const auto i = static_cast<std::uint32_t>(ii);
    make_room(part, cap, rc.m, row_max);
    rc.pj = part.partner.data();
    rc.pix = part.image_x.data();
    rc.piy = part.image_y.data();
    const std::size_t row_begin = rc.m;
    rc.xi = _mm512_set1_pd(pos_[i].x);
    rc.yi = _mm512_set1_pd(pos_[i].y);
    rc.zi = _mm512_set1_pd(pos_[i].z);
    rc.ri = _mm512_set1_pd(radius_[i] + skin_);
    rc.bi = body_[i];
    rc.far = 0;
    const std::uint32_t c = cell_of_[i];
    // Same cell: the atoms after i in the cell's list; then the forward runs of cells.
    rc.run(pos_in_cell_[i] + 1, cell_start_[c + 1]);
    const std::int32_t* const st = stencil_.data() + static_cast<std::size_t>(c) * kRuns * 2;
    for (int r = 0; r < kRuns; ++r) {
      rc.run(cell_start_[static_cast<std::uint32_t>(st[2 * r])], cell_start_[static_cast<std::uint32_t>(st[2 * r + 1])]);
    }
    if (rc.far != 0) {
      part.error = drift_error(i);
      return;
    }
    part.row_len[ii - first] = static_cast<std::uint32_t>(rc.m - row_begin);
  }
  close_part(part, rc.m);
}

#undef RHEOVANE_AVX512
#endif

void NeighborList::assemble(std::span<RowPart> parts) {
  for (const RowPart& part : parts) {
    if (!part.error.empty()) throw DemRefusal(part.error);
  }
  const std::size_t n = pos_.size();
  row_start.assign(n + 1, 0);
  for (const RowPart& part : parts) {
    for (std::size_t i = part.first; i < part.last; ++i) row_start[i + 1] = part.row_len[i - part.first];
  }
  for (std::size_t i = 0; i < n; ++i) row_start[i + 1] += row_start[i];
  if (parts.size() == 1) {
    // One part holds the whole list: swap, so each build reuses the other's storage.
    partner.swap(parts[0].partner);
    image_x.swap(parts[0].image_x);
    image_y.swap(parts[0].image_y);
  } else {
    partner.resize(row_start[n]);
    image_x.resize(row_start[n]);
    image_y.resize(row_start[n]);
    for (const RowPart& part : parts) {
      const std::size_t at = row_start[part.first];
      std::copy(part.partner.begin(), part.partner.end(), partner.begin() + static_cast<std::ptrdiff_t>(at));
      std::copy(part.image_x.begin(), part.image_x.end(), image_x.begin() + static_cast<std::ptrdiff_t>(at));
      std::copy(part.image_y.begin(), part.image_y.end(), image_y.begin() + static_cast<std::ptrdiff_t>(at));
    }
  }
  // With room to spare: assign() alone allocates exactly, so a list that grows by a few slots per
  // build (a bed settling) would take fresh pages, and their faults, at every build.
  if (shear.capacity() < partner.size()) shear.reserve(partner.size() + partner.size() / 4);
  if (held.capacity() < partner.size()) held.reserve(partner.size() + partner.size() / 4);
  shear.assign(partner.size(), Vec3{});
  held.assign(partner.size(), 0);
  if (keep_history_ && !hist_partner_.empty()) restore_history();
}

}  // namespace rheovane::dem
