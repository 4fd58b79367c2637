#include "mesh/model_file_checks.hpp"

#include <fmt/format.h>

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "thermoform/sim/errors.hpp"

namespace thermoform::sim::detail {
namespace {

/// The text lines of a file with their 1-based numbers, each split into whitespace-separated words.
class Lines {
 public:
  explicit Lines(std::string_view text, std::size_t begin = 0) : text_(text), at_(begin) {}

  /// The next line's words (empty for a blank line); false at the end of the text.
  bool next(std::vector<std::string_view>& words)
  {
    if (at_ >= text_.size()) {
      return false;
    }
    std::size_t end = text_.find('\n', at_);
    if (end == std::string_view::npos) {
      end = text_.size();
    }
    const std::string_view line = text_.substr(at_, end - at_);
    at_ = end + 1;
    ++number_;
    words.clear();
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && is_space(line[i])) {
        ++i;
      }
      const std::size_t start = i;
      while (i < line.size() && !is_space(line[i])) {
        ++i;
      }
      if (i > start) {
        words.push_back(line.substr(start, i - start));
      }
    }
    line_ = line;
    if (!line_.empty() && line_.back() == '\r') {
      line_.remove_suffix(1);
    }
    return true;
  }
  /// The next line with words; false at the end.
  bool next_nonblank(std::vector<std::string_view>& words)
  {
    while (next(words)) {
      if (!words.empty()) {
        return true;
      }
    }
    return false;
  }
  [[nodiscard]] int number() const { return number_; }
  /// The current line as written, shortened for messages.
  [[nodiscard]] std::string quoted() const
  {
    constexpr std::size_t shown = 60;
    return line_.size() <= shown ? fmt::format("'{}'", line_)
                                 : fmt::format("'{}...'", line_.substr(0, shown));
  }
  /// Offset of the first byte after the current line.
  [[nodiscard]] std::size_t offset() const { return at_; }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
  std::string_view text_;
  std::size_t at_ = 0;
  int number_ = 0;
  std::string_view line_;
};

bool is_number(std::string_view word)
{
  const std::string text(word);
  char* end = nullptr;
  errno = 0;
  (void)std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && !text.empty();
}

/// A non-negative integer word, or nullopt.
std::optional<std::size_t> to_count(std::string_view word)
{
  if (word.empty() || word.size() > 18) {
    return std::nullopt;
  }
  std::size_t value = 0;
  for (char c : word) {
    if (c < '0' || c > '9') {
      return std::nullopt;
    }
    value = value * 10 + static_cast<std::size_t>(c - '0');
  }
  return value;
}

[[noreturn]] void fail_at(const std::string& name, const Lines& lines, const std::string& problem)
{
  throw InputError(fmt::format("{}: line {}: {}", name, lines.number(), problem));
}

// ---- STL ----

// The unsigned integer of `size` bytes (at most 8) at `bytes[at]`.
std::uint64_t unsigned_at(const std::string& bytes, std::size_t at, std::size_t size, bool big_endian)
{
  std::uint64_t v = 0;
  for (std::size_t b = 0; b < size; ++b) {
    v = (v << 8) | static_cast<unsigned char>(bytes[at + (big_endian ? b : size - 1 - b)]);
  }
  return v;
}

std::uint32_t le32(const std::string& bytes, std::size_t at)
{
  return static_cast<std::uint32_t>(unsigned_at(bytes, at, 4, false));
}

// The message for a face corner that names no vertex; `index` as written.
std::string missing_vertex(std::size_t face, std::string_view index, std::size_t vertex_count)
{
  return fmt::format("face {} refers to vertex '{}', the file has vertices 0..{}", face, index,
                     static_cast<long long>(vertex_count) - 1);
}

void check_stl(const std::string& bytes, const std::string& name)
{
  if (bytes.size() >= 84) {
    const std::uint64_t triangles = le32(bytes, 80);
    if (84 + 50 * triangles == bytes.size()) {
      return;  // binary: the size proves the count; build_mold checks the coordinates
    }
  }
  const std::size_t first = bytes.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || bytes.compare(first, 5, "solid") != 0) {
    if (bytes.size() < 84) {
      throw InputError(
          fmt::format("{}: neither an ASCII STL (does not start with 'solid') nor a binary STL "
                      "({} bytes, shorter than the 84-byte header)",
                      name, bytes.size()));
    }
    const std::uint64_t triangles = le32(bytes, 80);
    throw InputError(
        fmt::format("{}: binary STL header says {} triangles ({} bytes) but the file has {} bytes", name,
                    triangles, 84 + 50 * triangles, bytes.size()));
  }
  Lines lines(bytes);
  std::vector<std::string_view> w;
  enum class Expect { solid, facet_or_end, outer_loop, vertex, endloop, endfacet, after_end };
  Expect expect = Expect::solid;
  int vertices = 0;
  int facets = 0;
  int facet_line = 0;
  auto numbers = [&](std::size_t from, const char* what) {
    if (w.size() != from + 3) {
      fail_at(name, lines,
              fmt::format("'{}' needs 3 coordinates, found {} ({})", what,
                          w.size() - std::min(w.size(), from), lines.quoted()));
    }
    for (std::size_t k = from; k < w.size(); ++k) {
      if (!is_number(w[k])) {
        fail_at(name, lines, fmt::format("'{}' is not a number ({})", w[k], lines.quoted()));
      }
    }
  };
  auto expected = [&](const char* what) {
    fail_at(name, lines, fmt::format("expected '{}', found {}", what, lines.quoted()));
  };
  while (lines.next_nonblank(w)) {
    switch (expect) {
      case Expect::solid:
      case Expect::after_end:
        if (w[0] != "solid") {
          expected("solid");
        }
        expect = Expect::facet_or_end;
        break;
      case Expect::facet_or_end:
        if (w[0] == "endsolid") {
          expect = Expect::after_end;
        } else if (w[0] == "facet") {
          if (w.size() < 2 || w[1] != "normal") {
            expected("facet normal");
          }
          numbers(2, "facet normal");
          facet_line = lines.number();
          expect = Expect::outer_loop;
        } else {
          expected("facet normal' or 'endsolid");
        }
        break;
      case Expect::outer_loop:
        if (w.size() != 2 || w[0] != "outer" || w[1] != "loop") {
          expected("outer loop");
        }
        vertices = 0;
        expect = Expect::vertex;
        break;
      case Expect::vertex:
        if (w[0] == "endloop" && vertices < 3) {
          fail_at(
              name, lines,
              fmt::format("the facet of line {} has {} vertices, a triangle needs 3", facet_line, vertices));
        }
        if (w[0] != "vertex") {
          expected("vertex");
        }
        numbers(1, "vertex");
        if (++vertices == 3) {
          expect = Expect::endloop;
        }
        break;
      case Expect::endloop:
        if (w[0] == "vertex") {
          fail_at(name, lines, fmt::format("the facet of line {} has more than 3 vertices", facet_line));
        }
        if (w[0] != "endloop") {
          expected("endloop");
        }
        expect = Expect::endfacet;
        break;
      case Expect::endfacet:
        if (w[0] != "endfacet") {
          expected("endfacet");
        }
        ++facets;
        expect = Expect::facet_or_end;
        break;
    }
  }
  if (expect != Expect::facet_or_end && expect != Expect::after_end) {
    throw InputError(fmt::format(
        "{}: the file ends inside {}", name,
        facet_line > 0 ? fmt::format("the facet of line {}", facet_line) : std::string("the header")));
  }
  if (facets == 0) {
    throw InputError(fmt::format("{}: an ASCII STL without facets", name));
  }
}

// ---- OFF ----

DeclaredCounts check_off(const std::string& bytes, const std::string& name)
{
  Lines lines(bytes);
  std::vector<std::string_view> w;
  auto no_comment = [&] {
    for (auto word : w) {
      if (word.front() == '#') {
        // OpenMesh's OFF reader takes a comment line for data and then reads garbage counts.
        fail_at(name, lines, "comments ('#') are not supported in OFF files here; remove the line");
      }
    }
  };
  if (!lines.next_nonblank(w)) {
    throw InputError(fmt::format("{}: no OFF header", name));
  }
  no_comment();
  std::string_view keyword = w[0];
  const std::string header(w[0]);
  // The header's prefixes, in their order: [ST][C][N]OFF.
  const auto take = [&](std::string_view prefix) {
    const bool has = keyword.starts_with(prefix);
    if (has) {
      keyword.remove_prefix(prefix.size());
    }
    return has;
  };
  const bool texcoords = take("ST");
  const bool colours = take("C");
  const bool normals = take("N");
  if (keyword.starts_with("4") || keyword.starts_with("n")) {
    fail_at(name, lines, fmt::format("{} (4D or nD vertices) is not supported: use 3D OFF", w[0]));
  }
  if (keyword != "OFF") {
    fail_at(name, lines, fmt::format("expected an OFF header ([ST][C][N]OFF), found {}", lines.quoted()));
  }
  if (w.size() == 2 && w[1] == "BINARY") {
    // The format is big-endian; OpenMesh reads it little-endian and trusts every count it reads (a
    // correct file took 2 GB under the fuzzer), so it is refused rather than misread.
    fail_at(name, lines, "binary OFF is not supported: save the model as ASCII OFF, STL or PLY");
  }
  if (w.size() > 1) {
    // OpenMesh takes the next line for the counts (a fuzz finding: it then reads past the data).
    fail_at(name, lines, fmt::format("put the counts on the line after '{}' ({})", w[0], lines.quoted()));
  }
  if (!lines.next_nonblank(w)) {
    throw InputError(fmt::format("{}: the file ends before the vertex and face counts", name));
  }
  no_comment();
  if (w.size() != 3) {
    // OpenMesh always reads a third count: without it the first vertex's x would be taken for it.
    fail_at(name, lines,
            fmt::format("expected the three counts 'vertices faces edges' (edges may be 0), found {}",
                        lines.quoted()));
  }
  const auto nv = to_count(w[0]);
  const auto nf = to_count(w[1]);
  if (!nv || !nf || !to_count(w[2])) {
    fail_at(name, lines, fmt::format("the counts must be non-negative integers, found {}", lines.quoted()));
  }
  // Each vertex line takes at least 6 bytes, each face line 8: a count the file cannot hold is a typo.
  if (*nv > bytes.size() / 6 || *nf > bytes.size() / 8) {
    fail_at(name, lines,
            fmt::format("{} vertices and {} faces cannot fit in a {}-byte file", *nv, *nf, bytes.size()));
  }
  for (std::size_t v = 0; v < *nv; ++v) {
    if (!lines.next_nonblank(w)) {
      throw InputError(fmt::format("{}: the file ends after {} of {} vertices", name, v, *nv));
    }
    no_comment();
    if (w.size() < 3) {
      fail_at(name, lines,
              fmt::format("vertex {} needs 3 coordinates, found {} ({})", v, w.size(), lines.quoted()));
    }
    for (auto word : w) {
      if (!is_number(word)) {
        fail_at(name, lines, fmt::format("vertex {}: '{}' is not a number", v, word));
      }
    }
    // OpenMesh reads the values the header declares, not lines: one value too many or too few
    // shifts every later one (a fuzz finding: a face count read from a vertex line, then 1 GiB).
    // A colour is 1 (an index) to 4 (RGBA) values.
    const std::size_t declared = 3 + (normals ? 3 : 0) + (texcoords ? 2 : 0);
    if (w.size() < declared + (colours ? 1 : 0) || w.size() > declared + (colours ? 4 : 0)) {
      fail_at(name, lines,
              fmt::format("vertex {} has {} values, but a '{}' vertex is {}{}{}{} ({})", v, w.size(), header,
                          "x y z", normals ? " nx ny nz" : "", colours ? " and a colour of 1-4 values" : "",
                          texcoords ? " s t" : "", lines.quoted()));
    }
  }
  for (std::size_t f = 0; f < *nf; ++f) {
    if (!lines.next_nonblank(w)) {
      throw InputError(fmt::format("{}: the file ends after {} of {} faces", name, f, *nf));
    }
    no_comment();
    const auto corners = to_count(w[0]);
    if (!corners || *corners < 3) {
      fail_at(
          name, lines,
          fmt::format("face {} must start with its corner count (3 or more), found {}", f, lines.quoted()));
    }
    if (w.size() < 1 + *corners) {
      fail_at(name, lines,
              fmt::format("face {} declares {} corners but lists {}", f, *corners, w.size() - 1));
    }
    for (std::size_t k = 1; k <= *corners; ++k) {
      const auto index = to_count(w[k]);
      if (!index || *index >= *nv) {
        fail_at(name, lines, missing_vertex(f, w[k], *nv));
      }
    }
    if (!colours && w.size() > 1 + *corners) {
      // OpenMesh reads the rest of a face line (a face colour) only under a C header; otherwise
      // the first extra value becomes the next face's corner count (a fuzz finding: 1.6 GB).
      fail_at(name, lines,
              fmt::format("face {} has {} more values after its {} corners; a face colour needs a C "
                          "header (COFF), an '{}' face has none ({})",
                          f, w.size() - 1 - *corners, *corners, header, lines.quoted()));
    }
    for (std::size_t k = 1 + *corners; k < w.size(); ++k) {
      if (!is_number(w[k])) {
        fail_at(name, lines, fmt::format("face {}: colour value '{}' is not a number", f, w[k]));
      }
    }
  }
  return {*nv, *nf};
}

// ---- PLY ----

// A PLY scalar type, resolved once from its name.
struct PlyType {
  std::string_view name;  ///< as the header writes it
  std::size_t size = 0;   ///< bytes
  bool is_signed = false;
  bool is_float = false;
};

struct PlyProperty {
  PlyType type;       ///< the scalar's type, or the list count's
  PlyType item_type;  ///< list: the items' type; size 0 for a scalar
  std::string name;
  bool vertex_indices = false;  ///< a face's vertex index list
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

std::optional<PlyType> ply_type(std::string_view name)
{
  static constexpr std::array<PlyType, 16> types{{
      {"char", 1, true, false},
      {"uchar", 1, false, false},
      {"int8", 1, true, false},
      {"uint8", 1, false, false},
      {"short", 2, true, false},
      {"ushort", 2, false, false},
      {"int16", 2, true, false},
      {"uint16", 2, false, false},
      {"int", 4, true, false},
      {"uint", 4, false, false},
      {"int32", 4, true, false},
      {"uint32", 4, false, false},
      {"float", 4, true, true},
      {"float32", 4, true, true},
      {"double", 8, true, true},
      {"float64", 8, true, true},
  }};
  for (const PlyType& type : types) {
    if (type.name == name) {
      return type;
    }
  }
  return std::nullopt;
}

// The integer of `type` at `bytes[at]`; nothing for a float type.
std::optional<std::int64_t> ply_integer(const std::string& bytes, std::size_t at, const PlyType& type,
                                        bool big_endian)
{
  if (type.is_float) {
    return std::nullopt;
  }
  const std::uint64_t raw = unsigned_at(bytes, at, type.size, big_endian);
  if (type.is_signed && type.size < 8 && (raw >> (8 * type.size - 1)) != 0) {
    return static_cast<std::int64_t>(raw) - (std::int64_t{1} << (8 * type.size));
  }
  return static_cast<std::int64_t>(raw);
}

// Walks a binary PLY body element by element: every list count must be an integer that the
// bytes left can hold, every face's vertex index must name a vertex. OpenMesh sizes a list by
// its count before reading it (a hand-made input to fuzz_mesh_ply: a count of 2^31 - 1 took 1 GiB).
void check_ply_binary_body(const std::string& bytes, std::size_t at, const std::vector<PlyElement>& elements,
                           bool big_endian, std::size_t vertex_count, const std::string& name)
{
  for (const auto& e : elements) {
    bool has_list = false;
    std::size_t fixed = 0;
    for (const auto& p : e.properties) {
      has_list = has_list || p.item_type.size != 0;
      fixed += p.type.size;
    }
    if (!has_list) {
      if (fixed * e.count > bytes.size() - at) {
        throw InputError(fmt::format("{}: the binary data ends before the {} {} items of {} bytes", name,
                                     e.count, e.name, fixed));
      }
      at += fixed * e.count;
      continue;
    }
    // Each item takes at least one byte (a list count), so this loop is bounded by the file.
    for (std::size_t i = 0; i < e.count; ++i) {
      for (const auto& p : e.properties) {
        if (bytes.size() - at < p.type.size) {
          throw InputError(fmt::format("{}: the binary data ends in {} {} of {}", name, e.name, i, e.count));
        }
        if (p.item_type.size == 0) {
          at += p.type.size;
          continue;
        }
        const auto items = ply_integer(bytes, at, p.type, big_endian);
        at += p.type.size;
        if (!items || *items < 0) {
          throw InputError(fmt::format("{}: {} {}: the list {} has a count of type {} that is {}", name,
                                       e.name, i, p.name, p.type.name,
                                       items ? "negative" : "not an integer"));
        }
        const auto count = static_cast<std::uint64_t>(*items);
        const std::size_t item_size = p.item_type.size;
        if (count > (bytes.size() - at) / item_size) {
          throw InputError(
              fmt::format("{}: {} {}: the list {} declares {} values, more than the {} bytes "
                          "left in the file hold",
                          name, e.name, i, p.name, count, bytes.size() - at));
        }
        for (std::uint64_t k = 0; p.vertex_indices && k < count; ++k) {
          const auto index = ply_integer(bytes, at + k * item_size, p.item_type, big_endian);
          if (!index || *index < 0 || static_cast<std::uint64_t>(*index) >= vertex_count) {
            throw InputError(fmt::format(
                "{}: {}", name,
                missing_vertex(i, index ? fmt::format("{}", *index) : std::string("(not an integer)"),
                               vertex_count)));
          }
        }
        at += count * item_size;
      }
    }
  }
}

DeclaredCounts check_ply(const std::string& bytes, const std::string& name)
{
  Lines lines(bytes);
  std::vector<std::string_view> w;
  if (!lines.next(w) || w.size() != 1 || w[0] != "ply") {
    throw InputError(fmt::format("{}: line 1: a PLY file starts with the line 'ply'", name));
  }
  std::string format;
  int format_line = 0;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (!ended && lines.next(w)) {
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") {
      continue;
    }
    if (w[0] == "format") {
      // OpenMesh reads the body by the first format line, this check by the last: with two, an ASCII
      // body passed as binary and OpenMesh read a list count of a billion (a fuzz finding).
      if (!format.empty()) {
        fail_at(name, lines, fmt::format("a second 'format' line; the first is line {}", format_line));
      }
      format_line = lines.number();
      // OpenMesh reads the version as a number and hangs on one it cannot parse (a fuzz finding).
      if (w.size() != 3 ||
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian") ||
          w[2] != "1.0") {
        fail_at(name, lines,
                fmt::format("expected 'format ascii|binary_little_endian|binary_big_endian 1.0', "
                            "found {}",
                            lines.quoted()));
      }
      format = std::string(w[1]);
    } else if (w[0] == "element") {
      const auto count = w.size() == 3 ? to_count(w[2]) : std::nullopt;
      if (!count) {
        fail_at(name, lines, fmt::format("expected 'element NAME COUNT', found {}", lines.quoted()));
      }
      // OpenMesh reads the count as a 32-bit unsigned int; a larger one fails the read and its header
      // loop then grows without bound (a fuzz finding: 1.2 GB from a 1.8 kB file).
      if (*count > std::numeric_limits<std::uint32_t>::max()) {
        fail_at(name, lines,
                fmt::format("element '{}' declares {} items, more than the {} a PLY file can hold here", w[1],
                            *count, std::numeric_limits<std::uint32_t>::max()));
      }
      elements.push_back({std::string(w[1]), *count, {}});
    } else if (w[0] == "property") {
      if (elements.empty()) {
        fail_at(name, lines, "a property before any element");
      }
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        const auto count_type = ply_type(w[2]);
        const auto item_type = ply_type(w[3]);
        if (!count_type || !item_type) {
          fail_at(name, lines, fmt::format("unknown type in {}", lines.quoted()));
        }
        p = {*count_type, *item_type, std::string(w[4]),
             elements.back().name == "face" && (w[4] == "vertex_indices" || w[4] == "vertex_index")};
      } else if (w.size() == 3) {
        const auto type = ply_type(w[1]);
        if (!type) {
          fail_at(name, lines, fmt::format("unknown type '{}'", w[1]));
        }
        p = {*type, PlyType{}, std::string(w[2]), false};
      } else {
        fail_at(name, lines,
                fmt::format("expected 'property TYPE NAME' or 'property list TYPE TYPE NAME', found {}",
                            lines.quoted()));
      }
      elements.back().properties.push_back(p);
    } else if (w[0] == "end_header") {
      ended = true;
    } else {
      fail_at(name, lines, fmt::format("unknown header line {}", lines.quoted()));
    }
  }
  if (!ended) {
    throw InputError(fmt::format("{}: the header has no 'end_header' line", name));
  }
  if (format.empty()) {
    throw InputError(fmt::format("{}: the header has no 'format' line", name));
  }
  DeclaredCounts declared;
  std::size_t vertex_count = 0;
  for (const auto& e : elements) {
    if (e.name == "vertex") {
      declared.vertices = vertex_count = e.count;
      for (const char* axis : {"x", "y", "z"}) {
        bool found = false;
        for (const auto& p : e.properties) {
          found = found || (p.name == axis && p.item_type.size == 0);
        }
        if (!found) {
          throw InputError(fmt::format("{}: the vertex element has no property '{}'", name, axis));
        }
      }
    } else if (e.name == "face") {
      declared.faces = e.count;
    }
  }
  if (!declared.vertices) {
    throw InputError(fmt::format("{}: the header declares no vertex element", name));
  }
  const std::size_t body = bytes.size() - std::min(bytes.size(), lines.offset());
  if (format != "ascii") {
    // The smallest body the header allows: every list empty.
    std::size_t need = 0;
    for (const auto& e : elements) {
      std::size_t per = 0;
      for (const auto& p : e.properties) {
        per += p.type.size;
      }
      if (per > 0 && e.count > (std::numeric_limits<std::size_t>::max() - need) / per) {
        need = std::numeric_limits<std::size_t>::max();
        break;
      }
      need += per * e.count;
    }
    if (need > body) {
      throw InputError(
          fmt::format("{}: the header declares {} vertices and {} faces, which need at least {} "
                      "bytes of binary data, but {} bytes follow end_header",
                      name, vertex_count, declared.faces.value_or(0), need, body));
    }
    check_ply_binary_body(bytes, lines.offset(), elements, format == "binary_big_endian", vertex_count, name);
    return declared;
  }
  for (const auto& e : elements) {
    // Fixed-size elements have exactly one value per property; a list's line has its count first.
    for (std::size_t i = 0; i < e.count; ++i) {
      if (!lines.next_nonblank(w)) {
        throw InputError(fmt::format("{}: the file ends after {} of {} {} lines", name, i, e.count, e.name));
      }
      std::size_t at = 0;
      for (const auto& p : e.properties) {
        if (at >= w.size()) {
          fail_at(name, lines,
                  fmt::format("{} {} has too few values for its properties ({})", e.name, i, lines.quoted()));
        }
        if (p.item_type.size == 0) {
          if (!is_number(w[at])) {
            fail_at(name, lines, fmt::format("{} {}: '{}' is not a number", e.name, i, w[at]));
          }
          ++at;
          continue;
        }
        const auto items = to_count(w[at]);
        if (!items || w.size() - at - 1 < *items) {
          fail_at(name, lines,
                  fmt::format("{} {}: the list {} declares {} values but the line has fewer ({})", e.name, i,
                              p.name, w[at], lines.quoted()));
        }
        for (std::size_t k = at + 1; k <= at + *items; ++k) {
          if (p.vertex_indices ? !to_count(w[k]) || *to_count(w[k]) >= vertex_count : !is_number(w[k])) {
            fail_at(name, lines,
                    p.vertex_indices ? missing_vertex(i, w[k], vertex_count)
                                     : fmt::format("{} {}: '{}' is not a number", e.name, i, w[k]));
          }
        }
        at += 1 + *items;
      }
      if (at != w.size()) {
        fail_at(name, lines,
                fmt::format("{} {} has {} values, its properties take {} ({})", e.name, i, w.size(), at,
                            lines.quoted()));
      }
    }
  }
  return declared;
}

// ---- glTF ----

// glTF 2.0 requires every buffer's byteLength, at least 1. tinygltf 2.7 takes the address of a
// .glb buffer's first byte before it copies, so a buffer of length 0 threw std::out_of_range from
// inside the library (a fuzz finding).
void check_gltf_buffers(std::string_view json_text, const std::string& name)
{
  // Parsed as tinygltf parses it (nlohmann's reader, the last of duplicate keys wins), not by our
  // strict reader: the check must see the buffers tinygltf will see. JSON it cannot parse is
  // left to tinygltf to report.
  const nlohmann::json doc = nlohmann::json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object()) {
    return;
  }
  const auto buffers = doc.find("buffers");
  if (buffers == doc.end() || !buffers->is_array()) {
    return;
  }
  for (std::size_t i = 0; i < buffers->size(); ++i) {
    const nlohmann::json& buffer = (*buffers)[i];
    const auto length = buffer.is_object() ? buffer.find("byteLength") : buffer.end();
    const bool present = buffer.is_object() && length != buffer.end();
    if (!present || !length->is_number() || !(length->get<double>() >= 1.0)) {
      throw InputError(fmt::format("{}: buffer {} needs a byteLength of at least 1 (glTF 2.0), found {}",
                                   name, i, present ? length->dump() : std::string("none")));
    }
  }
}

// A .glb: 12-byte header (magic, version, length), then chunks of length, type and data, all
// little-endian; the first is the JSON. A container tinygltf refuses anyway is left to it.
void check_glb(const std::string& bytes, const std::string& name)
{
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || bytes.compare(16, 4, "JSON") != 0 ||
      le32(bytes, 12) > bytes.size() - 20) {
    return;
  }
  // The BIN chunk, when there is one, must fit after its 8-byte header. tinygltf 2.7 leaves those
  // 8 bytes out of its own check and then copied up to 8 bytes past the file (a fuzz finding).
  const std::size_t bin = 20 + std::size_t{le32(bytes, 12)};
  if (bytes.size() - bin >= 8 && std::size_t{le32(bytes, bin)} > bytes.size() - bin - 8) {
    throw InputError(fmt::format("{}: the .glb's BIN chunk declares {} bytes, but only {} follow its header",
                                 name, le32(bytes, bin), bytes.size() - bin - 8));
  }
  check_gltf_buffers(std::string_view(bytes).substr(20, le32(bytes, 12)), name);
}

}  // namespace

DeclaredCounts check_model_file(const std::string& bytes, const std::string& format, const std::string& name)
{
  if (format == "stl") {
    check_stl(bytes, name);
    return {};
  }
  if (format == "off") {
    return check_off(bytes, name);
  }
  if (format == "ply") {
    return check_ply(bytes, name);
  }
  if (format == "glb") {
    check_glb(bytes, name);
  } else if (format == "gltf") {
    check_gltf_buffers(bytes, name);
  }
  return {};
}

}  // namespace thermoform::sim::detail
