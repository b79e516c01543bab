#pragma once
// Walks over the neighbour list's pairs and over the grains touching walls, for the measurements and
// reports that run between steps (energy, snapshot, the overlap refusal). Internal header.
#include "contact_kernel.hpp"
#include "rheovane/dem/system.hpp"

namespace rheovane::dem {

template <class Fn>
void System::for_each_listed_pair(Fn&& fn) const {
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    for (std::uint32_t s = nl_.row_start[i]; s < nl_.row_start[i + 1]; ++s) {
      const std::uint32_t j = nl_.partner[s];
      const Vec3 d{pos_[i].x - pos_[j].x + nl_.shift_x(s), pos_[i].y - pos_[j].y + nl_.shift_y(s),
                   pos_[i].z - pos_[j].z};
      fn(i, j, s, d);
    }
  }
}

template <class Fn>
void System::for_each_wall_contact(Fn&& fn) const {
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    for (std::size_t i = 0; i < pos_.size(); ++i) {
      if (cls_[i] == static_cast<std::uint8_t>(AtomClass::bottom)) continue;
      Vec3 d;
      double h = 0.0;
      if (!detail::wall_contact_vector(walls_[w], wall_z(w), pos_[i], radius_[i], d, h)) continue;
      fn(w, i, h);
    }
  }
}

}  // namespace rheovane::dem
