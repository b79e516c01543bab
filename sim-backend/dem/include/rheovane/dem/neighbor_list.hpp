#pragma once
// Verlet neighbour list with a skin, built from a cell list, holding the tangential contact history
// next to each pair slot (the LAMMPS fix neigh/history layout, without its per-atom pages): history
// moves to the new list at a rebuild through a per-atom bucket of active contacts, so the force loop
// never searches or hashes. Half list (each pair once), periodic in x and/or y by stored image shifts.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem {

struct BoxSpec {
  bool periodic_x = false;
  bool periodic_y = false;
  double lx = 0.0;  // period in x (box spans [0, lx) for binning)
  double ly = 0.0;
};

class NeighborList {
 public:
  // Pair slots of atom i are [row_start[i], row_start[i+1]).
  std::vector<std::uint32_t> row_start;
  std::vector<std::uint32_t> partner;
  // Minimum image: (x_i - x_j) + image_x * lx. Positions are never wrapped, so the counts are whole
  // periods; 16 bits keep the slot small (a grain would have to drift 30000 periods to overflow).
  std::vector<std::int16_t> image_x;
  std::vector<std::int16_t> image_y;
  double period_x = 0.0, period_y = 0.0;
  double shift_x(std::size_t s) const { return image_x[s] * period_x; }
  double shift_y(std::size_t s) const { return image_y[s] * period_y; }
  std::vector<Vec3> shear;      // tangential displacement, oriented i -> j (friction only)
  std::vector<std::uint8_t> held;  // 1 while the slot carries history (a byte to scan, not 24)
  // Check a row's candidates eight at a time (AVX-512 F and VL; the caller checks the CPU has them):
  // the same list, slot for slot (tests/dem/neighbor_list_test.cpp).
  bool avx512 = false;

  // The list holds pairs closer than r_i + r_j + skin. Pairs of atoms with the same body id >= 0
  // (glued grains) are left out. With keep_history, shear values of pairs still present are carried
  // over; `renumber` (old index -> new index, may be empty) says how atoms were permuted since the
  // last build. A build has three stages, so that threads can share the middle one: prepare (one
  // thread: history stash, cells, stencil; throws DemRefusal if a periodic length holds fewer than 3
  // cells; the spans must stay valid until assemble), build_rows (any thread, rows [first, last) into
  // its own part), assemble (one thread: parts covering all rows in order; throws DemRefusal for an
  // atom that drifted too far).
  struct alignas(64) RowPart {
    std::size_t first = 0, last = 0;
    std::vector<std::uint32_t> partner, row_len;
    std::vector<std::int16_t> image_x, image_y;
    std::string error;
  };
  void prepare(std::span<const Vec3> pos, std::span<const double> radius, std::span<const std::int32_t> body,
               const BoxSpec& box, double skin, bool keep_history, std::span<const std::uint32_t> renumber);
  void build_rows(std::size_t first, std::size_t last, RowPart& part) const;
  void assemble(std::span<RowPart> parts);

  // Cell of each atom at the last build, and the cell count: spatial sorting reuses them.
  std::span<const std::uint32_t> cell_of() const { return cell_of_; }
  std::size_t cell_count() const { return cell_count_; }
  std::size_t slots() const { return partner.size(); }
  std::size_t bytes() const;
  static std::size_t bytes(const RowPart& part);

 private:
  void bin(std::span<const Vec3> pos, const BoxSpec& box, double cutoff);
  void copy_in_cell_order(std::span<const Vec3> pos, std::span<const double> radius, std::span<const std::int32_t> body);
  void build_rows_avx512(std::size_t first, std::size_t last, RowPart& part) const;
  void stash_history(std::size_t n, std::span<const std::uint32_t> renumber);
  void restore_history();

  // Cell grid.
  std::size_t nx_ = 1, ny_ = 1, nz_ = 1, cell_count_ = 0;
  double cx_ = 1.0, cy_ = 1.0, cz_ = 1.0, x0_ = 0.0, y0_ = 0.0, z0_ = 0.0;
  std::vector<std::uint32_t> cell_of_, cell_start_, cell_atoms_, pos_in_cell_;
  // Active contacts of the previous list, bucketed by the lower atom index: (higher index, shear).
  std::vector<std::uint32_t> hist_start_, hist_partner_;
  std::vector<Vec3> hist_shear_;
  std::vector<std::uint32_t> scratch_;
  static constexpr int kRuns = 10;     // runs of consecutive cells in a forward stencil, at most
  std::vector<std::int32_t> stencil_;  // per cell: kRuns [first, end) cell ranges (empty: 0, 0)
  // The atoms' positions, radii and bodies in cell_atoms_ order (avx512 only): a run of cells is one
  // contiguous range of each, loaded eight at a time.
  std::vector<double> cell_x_, cell_y_, cell_z_, cell_r_;
  std::vector<std::int32_t> cell_body_;
  // What prepare() saw, for build_rows and assemble.
  std::span<const Vec3> pos_;
  std::span<const double> radius_;
  std::span<const std::int32_t> body_;
  double skin_ = 0.0;
  bool keep_history_ = false;
  std::size_t max_occ_ = 0;
};

}  // namespace rheovane::dem
