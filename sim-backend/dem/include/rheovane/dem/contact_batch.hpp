#pragma once
// A thread's candidate contacts gathered into structure-of-arrays columns, so that the contact law
// runs over many pairs at once in SIMD lanes instead of one dependent chain (sqrt, 1/r, the Coulomb
// cap) per pair. The force loop gathers whole rows, evaluates, then scatters in the original order,
// so every sum is formed exactly as before and results stay bitwise identical. The contact law's own
// parameters take `law_params` columns from `params` on, filled without the loop naming them. Used by
// System only.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rheovane::dem::detail {

// One per thread, each on its own cache lines: the force loop appends to its row lists at every row.
struct alignas(64) ContactBatch {
  // Inputs: geometry, kinematics, the shear history (updated in place), the rolling resistance's
  // (relative spin, lever, viscous core; filled only when it is on), then the law's parameters.
  // Outputs: force on i, torque factor, rolling torque on i, dissipated energy, overlap; then the
  // energy each entry adds to the ledger's boundary and bulk sums (the pair loop's, from the flags).
  enum Column : std::size_t {
    dx, dy, dz, rsq, radsum, vx, vy, vz, wx, wy, wz, meff, shx, shy, shz, ox, oy, oz, roll_arm, roll_visc,
    fx, fy, fz, tx, ty, tz, mx, my, mz, dissipated, overlap, diss_boundary, diss_bulk, params
  };
  static constexpr std::uint8_t kBroken = 1, kBoundary = 2;

  // Entries per column, fixed so that every column is one base register plus a constant offset in the
  // gather (a stride read at run time cost a register and an add per column per pair). A chunk is
  // flushed at the first row boundary past kContactChunk entries, so 264 holds any row of up to 200
  // kept pairs; a longer row (a grain touching hundreds: only with extreme size ratios) is split at
  // kCapacity, and its own sum is then added in two parts. 264 doubles are 33 cache lines, so the
  // columns' starts fall in different L1 sets.
  static constexpr std::size_t kCapacity = 264;

  std::size_t law_params = 0;
  std::vector<double> data;            // column-major, stride kCapacity
  std::vector<std::uint32_t> j, slot;  // per entry
  std::vector<std::uint8_t> flags;     // kBroken: the pair separated this step (history zeroed)
  std::vector<double> broken_energy;   // spring energy a broken contact lost (ledger)
  std::vector<std::uint32_t> row_of;  // per entry: its row atom (one more: the scatter's end marker)

  std::size_t column_count() const { return params + law_params; }
  double* col(std::size_t c) { return data.data() + c * kCapacity; }

  // Only ever called with the batch empty (after a flush), so nothing needs copying.
  void ensure(std::size_t parameter_columns) {
    if (!data.empty() && parameter_columns == law_params) return;
    law_params = parameter_columns;
    data.assign(kCapacity * column_count(), 0.0);
    j.resize(kCapacity);
    slot.resize(kCapacity);
    flags.resize(kCapacity);
    broken_energy.resize(kCapacity);
    row_of.resize(kCapacity + 1);
  }
  std::size_t bytes() const {
    return data.capacity() * sizeof(double) + (j.capacity() + slot.capacity()) * 4 + flags.capacity() +
           broken_energy.capacity() * sizeof(double) + row_of.capacity() * 4;
  }
};

}  // namespace rheovane::dem::detail
