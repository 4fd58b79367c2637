#pragma once
// The one way to read a JSON file or object strictly: these keys, these types and ranges, these
// defaults, every other key an error, and every error one line naming the file and the field
// (Klipper's config.getfloat(name, default, minval=, maxval=) and check_unused_options).
//
//   base::ObjectReader r(base::read_json_file(path), path.string());
//   double period = r.number_or("scan_period_ms", 10.0, {1.0, 1000.0});
//   auto socket = r.optional_object("socket");        // reads "socket.path", ...
//   r.finish();                                       // "x.json: sockett: unknown key"

#include <array>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "thermoform/base/enum_names.hpp"

namespace thermoform::base {

using Json = nlohmann::json;

/// A document that does not validate. what() is one line, "source: field: problem", leaving out
/// the parts that are empty: "thermoformd.json: socket.mode: expected a string, got number".
class JsonError : public std::runtime_error {
 public:
  JsonError(std::string source, std::string field, std::string problem);
  /// The file (or another name of the document, e.g. "job"); may be empty.
  [[nodiscard]] const std::string& source() const noexcept { return source_; }
  /// The dotted path of the field ("devices.io.port", "allowed_roots[1]"); empty for the document.
  [[nodiscard]] const std::string& field() const noexcept { return field_; }
  /// What is wrong with it ("missing", "unknown key", "0.5 is outside [1, 1000]").
  [[nodiscard]] const std::string& problem() const noexcept { return problem_; }

 private:
  std::string source_;
  std::string field_;
  std::string problem_;
};

/// Parses JSON text strictly: a syntax error names the line and column, and a key that appears
/// twice in one object is an error (nlohmann would silently keep the last). Throws JsonError.
[[nodiscard]] Json parse_json_text(std::string_view text, const std::string& source);

/// Reads and parses a file as parse_json_text does; the path is the source. Throws JsonError
/// ("no such file", "cannot open").
[[nodiscard]] Json read_json_file(const std::filesystem::path& path);

/// Closed interval [min, max] for a number or an integer; `what` names the kind of value for the
/// message ("a TCP port": "0 is not a TCP port (outside [1, 65535])").
template <class T>
struct Range {
  T min = std::numeric_limits<T>::lowest();
  T max = std::numeric_limits<T>::max();
  std::string_view what = {};
};

/// The JSON type a field must have, for FieldSpec and messages.
enum class JsonType { any, string, number, integer, boolean, object, array, string_array };

constexpr std::array<EnumName<JsonType>, 8> enum_names(JsonType)
{
  return {{{JsonType::any, "any"},
           {JsonType::string, "string"},
           {JsonType::number, "number"},
           {JsonType::integer, "integer"},
           {JsonType::boolean, "boolean"},
           {JsonType::object, "object"},
           {JsonType::array, "array"},
           {JsonType::string_array, "string_array"}}};
}

/// The message name of a type ("a string", "an array of strings").
[[nodiscard]] std::string describe(JsonType type);

/// One declared field of an object, for ObjectReader::check (e.g. a JSON-RPC method's params).
struct FieldSpec {
  std::string_view name;
  JsonType type = JsonType::any;
  bool required = false;
};

/// Reads one JSON object. Every getter marks its key as read; finish() rejects the keys no getter
/// read. Getters throw JsonError naming `source` and the field's path: "missing" for a required
/// key, "expected a number, got string" for a wrong type, "... is outside [min, max]" for a range.
/// The object must outlive the reader.
class ObjectReader {
 public:
  /// `path` is the object's own field path ("" for a document, "socket" for a nested object).
  /// Throws JsonError when `object` is not an object ("expected an object, got array").
  ObjectReader(const Json& object, std::string source, std::string path = {});
  /// The reader keeps a reference: a temporary object would dangle.
  ObjectReader(Json&& object, std::string source, std::string path = {}) = delete;

  /// The path of `key` in this object ("socket.mode").
  [[nodiscard]] std::string field(std::string_view key) const;
  [[nodiscard]] const std::string& source() const noexcept { return source_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] bool contains(std::string_view key) const;

  /// Throws JsonError for `key` of this object ("socket.mode: <problem>").
  [[noreturn]] void fail(std::string_view key, const std::string& problem) const;
  /// Throws JsonError for this object itself ("signals: estop is required but not bound").
  [[noreturn]] void fail(const std::string& problem) const;

  /// The value of `key`, any type: required, or nullptr when absent.
  [[nodiscard]] const Json& value(std::string_view key);
  [[nodiscard]] const Json* optional_value(std::string_view key);

  [[nodiscard]] double number(std::string_view key, Range<double> range = {});
  [[nodiscard]] double number_or(std::string_view key, double fallback, Range<double> range = {});
  [[nodiscard]] std::optional<double> optional_number(std::string_view key, Range<double> range = {});

  /// Integers must be written without a fraction or exponent ("5", not "5.0").
  [[nodiscard]] std::int64_t integer(std::string_view key, Range<std::int64_t> range = {});
  [[nodiscard]] std::int64_t integer_or(std::string_view key, std::int64_t fallback,
                                        Range<std::int64_t> range = {});
  [[nodiscard]] std::optional<std::int64_t> optional_integer(std::string_view key,
                                                             Range<std::int64_t> range = {});

  [[nodiscard]] bool boolean(std::string_view key);
  [[nodiscard]] bool boolean_or(std::string_view key, bool fallback);
  [[nodiscard]] std::optional<bool> optional_boolean(std::string_view key);

  [[nodiscard]] std::string string(std::string_view key);
  [[nodiscard]] std::string string_or(std::string_view key, std::string fallback);
  [[nodiscard]] std::optional<std::string> optional_string(std::string_view key);
  /// A string that must be one of `choices`: "\"loud\" is not one of trace, debug, info".
  [[nodiscard]] std::string choice_or(std::string_view key, std::string fallback,
                                      std::initializer_list<std::string_view> choices);

  /// An array of strings; an element of another type is named by its index ("roots[1]").
  [[nodiscard]] std::optional<std::vector<std::string>> optional_strings(std::string_view key);

  /// A nested object, read by its own reader (whose finish() the caller calls).
  [[nodiscard]] ObjectReader object(std::string_view key);
  [[nodiscard]] std::optional<ObjectReader> optional_object(std::string_view key);

  /// Marks every key read and returns the object, for maps whose keys are names ("devices").
  [[nodiscard]] const Json& entries();

  /// Checks `fields` all at once: no other key, each required one present, each of its type.
  void check(std::span<const FieldSpec> fields);

  /// Throws JsonError "unknown key" for the first key (in key order) no getter or check() read.
  void finish() const;

 private:
  const Json* find(std::string_view key);
  void expect(std::string_view key, const Json& value, JsonType type) const;

  const Json* object_;
  std::string source_;
  std::string path_;
  std::set<std::string, std::less<>> read_;
};

}  // namespace thermoform::base
