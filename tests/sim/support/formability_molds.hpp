#pragma once
// Molds the formability tests generate: shapes a shop's rules of thumb are about (posts close together,
// wells, overhangs), made exactly so the findings' positions can be checked.

#include <utility>
#include <vector>

#include "thermoform/sim/geometry.hpp"
#include "thermoform/sim/profiles.hpp"

namespace thermoform::sim::testing {

/// A closed surface of revolution around z: `profile` is (radius, z) from the bottom ring to the top
/// ring, closed by a fan at each end; `segments` around.
[[nodiscard]] Mold lathe(const std::vector<std::pair<double, double>>& profile, int segments,
                         const MachineProfile& machine = {});

/// Two posts `post_height` tall standing on a 2 mm base, `slot` apart, 20 mm long in x and 8 mm deep in y:
/// a U profile in x-z extruded along y. The loader orients it.
[[nodiscard]] Mold two_posts(double slot, double post_height);

}  // namespace thermoform::sim::testing
