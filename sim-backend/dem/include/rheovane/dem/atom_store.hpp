#pragma once
// The per-atom state of a DEM system as structure-of-arrays columns. Every column is registered once,
// with what a spatial sort does to it, so the sort and the memory count walk the registry instead of
// a hand-kept list (a column left off such a list is silently not permuted, or not counted). Free
// grains occupy [0, n_free), body members follow in body order; only free grains are ever reordered.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem {

class AtomStore {
 public:
  // with_grains: free grains are reordered with the sort; rebuilt: rewritten after every sort (so
  // reordering it would be wasted work); blocked_with_grains: one block of size() atoms per wall.
  enum class Sort : std::uint8_t { with_grains, rebuilt, blocked_with_grains };

  AtomStore();
  AtomStore(const AtomStore&) = delete;
  AtomStore& operator=(const AtomStore&) = delete;

  std::vector<Vec3> pos, vel, force, omega, torque;
  std::vector<Vec3> pos_at_build;  // positions at the last neighbour build
  std::vector<Vec3> pos_at_inner;  // positions at the last inner-list build
  std::vector<double> radius, mass, inv_mass, inv_inertia;
  std::vector<double> meff_mass;  // the mass a contact sees (a body member: the body's)
  std::vector<std::uint8_t> cls;  // AtomClass
  std::vector<std::int32_t> body_of;  // body index, -1 for free grains
  std::vector<std::uint32_t> tag;     // the atom's number at creation (stable across sorts)
  std::vector<Vec3> wall_shear;       // [wall * size() + atom]: grain-wall tangential history
  std::size_t n_free = 0;

  std::size_t size() const { return pos.size(); }
  // Reorders the free grains of every sorted column: new position k holds old atom new_to_old[k].
  void permute_grains(std::span<const std::uint32_t> new_to_old);
  // Bytes held by every registered column.
  std::size_t bytes() const;

 private:
  struct Entry {
    void* column;
    Sort sort;
    std::size_t (*bytes)(const void* column);
    void (*permute)(void* column, std::span<const std::uint32_t> new_to_old, std::size_t block,
                    std::vector<unsigned char>& scratch);
  };
  template <class T>
  void add(std::vector<T>& column, Sort sort);
  std::vector<Entry> columns_;
  std::vector<unsigned char> scratch_;  // a sort's copy of one column (no allocation once grown)
};

}  // namespace rheovane::dem
