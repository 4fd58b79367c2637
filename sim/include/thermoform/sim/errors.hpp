#pragma once

#include <stdexcept>
#include <string>

namespace thermoform::sim {

/// A problem with what the user gave us (a model, a profile, an option). The
/// message is one line that names the file or field and the problem, e.g.
/// "model.stl: 3 non-manifold edges (first at vertex 118)". CLIs print it and exit 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace thermoform::sim
