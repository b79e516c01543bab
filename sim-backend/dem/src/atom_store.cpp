// The atom store's column registry: the spatial sort and the memory count of every per-atom column.
#include "rheovane/dem/atom_store.hpp"

#include <cstring>
#include <type_traits>

namespace rheovane::dem {
namespace {

template <class T>
std::size_t column_bytes(const void* column) {
  return static_cast<const std::vector<T>*>(column)->capacity() * sizeof(T);
}

// Reorders the first new_to_old.size() entries of every block of `block` entries (block 0: one block).
template <class T>
void permute_column(void* column, std::span<const std::uint32_t> new_to_old, std::size_t block,
                    std::vector<unsigned char>& scratch) {
  static_assert(std::is_trivially_copyable_v<T>);
  auto& v = *static_cast<std::vector<T>*>(column);
  const std::size_t n = new_to_old.size();
  if (block == 0) block = v.size();
  scratch.resize(n * sizeof(T));
  for (std::size_t first = 0; first + n <= v.size() && block > 0; first += block) {
    T* const base = v.data() + first;
    std::memcpy(scratch.data(), base, n * sizeof(T));
    const T* const old = reinterpret_cast<const T*>(scratch.data());
    for (std::size_t k = 0; k < n; ++k) base[k] = old[new_to_old[k]];
  }
}

}  // namespace

template <class T>
void AtomStore::add(std::vector<T>& column, Sort sort) {
  columns_.push_back({&column, sort, &column_bytes<T>, &permute_column<T>});
}

AtomStore::AtomStore() {
  for (auto* c : {&pos, &vel, &force, &omega, &torque}) add(*c, Sort::with_grains);
  add(pos_at_build, Sort::rebuilt);
  add(pos_at_inner, Sort::rebuilt);
  for (auto* c : {&radius, &mass, &inv_mass, &inv_inertia, &meff_mass}) add(*c, Sort::with_grains);
  add(cls, Sort::with_grains);
  add(body_of, Sort::with_grains);
  add(tag, Sort::with_grains);
  add(wall_shear, Sort::blocked_with_grains);
}

void AtomStore::permute_grains(std::span<const std::uint32_t> new_to_old) {
  for (const Entry& e : columns_) {
    if (e.sort == Sort::rebuilt) continue;
    e.permute(e.column, new_to_old, e.sort == Sort::blocked_with_grains ? size() : 0, scratch_);
  }
}

std::size_t AtomStore::bytes() const {
  std::size_t b = scratch_.capacity();
  for (const Entry& e : columns_) b += e.bytes(e.column);
  return b;
}

}  // namespace rheovane::dem
