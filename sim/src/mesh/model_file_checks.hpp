#pragma once
// Internal: the structure of STL, PLY and OFF files, checked before OpenMesh reads them, and of glTF
// files before tinygltf does. OpenMesh's readers skip lines they cannot parse, read past a truncated
// file, and loop on a face count they misread; tinygltf 2.7 reads past a short .glb chunk and throws
// on an empty buffer. These checks find the line or the part and say what is wrong with it instead.

#include <cstddef>
#include <optional>
#include <string>

namespace thermoform::sim::detail {

/// What the file's header declares, for comparing with what the reader delivered.
struct DeclaredCounts {
  std::optional<std::size_t> vertices;
  std::optional<std::size_t> faces;
};

/// Checks `bytes`, the whole content of the model file `name` in `format` ("stl", "ply", "off",
/// "glb", "gltf").
/// ASCII STL: every line (solid/facet normal/outer loop/3 vertex/endloop/endfacet/endsolid, three
/// numbers per vertex and normal). Binary STL: the size matches the triangle count. OFF: the header,
/// the counts, every vertex and face line (indices in range). PLY: the header, and that the body is
/// long enough for the declared elements (ASCII: every vertex and face line, indices in range; binary:
/// every list count and face index). glTF: a .glb's BIN chunk fits the file, every buffer has a
/// byteLength of at least 1.
/// Throws InputError "<name>: line N: <problem>" (or "<name>: <problem>" for binary data).
DeclaredCounts check_model_file(const std::string& bytes, const std::string& format, const std::string& name);

}  // namespace thermoform::sim::detail
