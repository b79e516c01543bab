#pragma once
// The contact law over a gathered batch in the widest SIMD lanes the run chose (baseline 2, AVX2 4,
// AVX-512 8; every width gives the same bits). Shared by the pair loop and the wall loop; defined and
// instantiated in force_loop.cpp. Internal header.
#include <cstddef>

#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/system.hpp"

namespace rheovane::dem::detail {

// Entries [0, n) of b: forces, torque factors, dissipation and overlaps from its inputs; the shear
// history columns updated in place.
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void evaluate_contacts(SimdLevel level, ContactBatch& b, std::size_t n, double dt);

// Entries per evaluation: the columns stay in L1.
constexpr std::size_t kContactChunk = 64;

}  // namespace rheovane::dem::detail
