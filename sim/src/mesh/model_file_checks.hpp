#pragma once
// Internal: the structure of STL, PLY and OFF files, checked before OpenMesh reads them. OpenMesh's
// readers skip lines they cannot parse, read past a truncated file, and loop on a face count they
// misread; these checks find the line and say what is wrong with it instead.

#include <cstddef>
#include <optional>
#include <string>

namespace thermoform::sim::detail {

/// What the file's header declares, for comparing with what the reader delivered.
struct DeclaredCounts {
  std::optional<std::size_t> vertices;
  std::optional<std::size_t> faces;
};

/// Checks `bytes`, the whole content of the model file `name` in `format` ("stl", "ply", "off").
/// ASCII STL: every line (solid/facet normal/outer loop/3 vertex/endloop/endfacet/endsolid, three
/// numbers per vertex and normal). Binary STL: the size matches the triangle count. OFF: the header,
/// the counts, every vertex and face line (indices in range). PLY: the header, and that the body is
/// long enough for the declared elements (ASCII: every vertex and face line, indices in range).
/// Throws InputError "<name>: line N: <problem>" (or "<name>: <problem>" for binary data).
DeclaredCounts check_model_file(const std::string& bytes, const std::string& format, const std::string& name);

}  // namespace thermoform::sim::detail
