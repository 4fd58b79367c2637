#pragma once
// How far a forming is from a tight reference forming of the same sheet mesh: the accuracy gate every
// solver change passes (`thermoform-sim bench --compare`).

#include "thermoform/sim/bench.hpp"

#include "forming/formed_sheet.hpp"

namespace thermoform::sim {

/// Compares two formings of the same sheet mesh vertex by vertex. The regions come from the
/// reference: a vertex with a triangle of A'/A < 1 is in a web (compressed free sheet, however it
/// ended); otherwise an attached vertex is on the bed below `bed_height_mm`, on the model above it;
/// free sheet outside the webs counts with the webs. The thickness is compared on the triangles
/// stretched in the reference, the folds' (A'/A < 1) area ratio apart. Throws std::invalid_argument
/// when the meshes differ.
[[nodiscard]] FormingDifference compare_formings(const FormedSheet& tested, const FormedSheet& reference,
                                                 double thickness_mm, double bed_height_mm);

}  // namespace thermoform::sim
