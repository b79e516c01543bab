#pragma once
// Walks over the neighbour list's pairs and over the grains touching walls, for the measurements and
// reports that run between steps (energy, snapshot, the overlap refusal). Internal header.
#include "contact_kernel.hpp"
#include "rheovane/dem/system.hpp"

namespace rheovane::dem {

template <class Fn>
void System::for_each_listed_pair(Fn&& fn) const {
  for (std::size_t i = 0; i < a_.pos.size(); ++i) {
    for (std::uint32_t s = nl_.row_start[i]; s < nl_.row_start[i + 1]; ++s) {
      const std::uint32_t j = nl_.partner[s];
      const Vec3 d{a_.pos[i].x - a_.pos[j].x + nl_.shift_x(s), a_.pos[i].y - a_.pos[j].y + nl_.shift_y(s),
                   a_.pos[i].z - a_.pos[j].z};
      fn(i, j, s, d);
    }
  }
}

template <class Fn>
void System::for_each_wall_contact(Fn&& fn) const {
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    for (std::size_t i = 0; i < a_.pos.size(); ++i) {
      if (a_.cls[i] == static_cast<std::uint8_t>(AtomClass::bottom)) continue;
      Vec3 d;
      double h = 0.0;
      if (!detail::wall_contact_vector(walls_[w], wall_z(w), a_.pos[i], a_.radius[i], d, h)) continue;
      fn(w, i, h);
    }
  }
}

}  // namespace rheovane::dem
