#include "thermoform/base/strict_json.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <system_error>

namespace thermoform::base {

namespace {

std::string join_message(const std::string& source, const std::string& field, const std::string& problem)
{
  std::string out;
  for (const std::string* part : {&source, &field, &problem}) {
    if (!part->empty()) {
      out += (out.empty() ? "" : ": ") + *part;
    }
  }
  return out;
}

bool has_type(const Json& value, JsonType type)
{
  switch (type) {
    case JsonType::any:
      return true;
    case JsonType::string:
      return value.is_string();
    case JsonType::number:
      return value.is_number();
    case JsonType::integer:
      return value.is_number_integer();
    case JsonType::boolean:
      return value.is_boolean();
    case JsonType::object:
      return value.is_object();
    case JsonType::array:
    case JsonType::string_array:
      return value.is_array();
  }
  return false;
}

template <class Value, class T>
std::string range_problem(Value value, const Range<T>& range)
{
  if (range.what.empty()) {
    return fmt::format("{} is outside [{}, {}]", value, range.min, range.max);
  }
  return fmt::format("{} is not {} (outside [{}, {}])", value, range.what, range.min, range.max);
}

/// nlohmann's message without its "[json.exception.parse_error.101] parse error at line 1, column 2: ".
std::string parse_problem(const std::string& what)
{
  std::string text = what;
  if (const auto bracket = text.find("] "); bracket != std::string::npos) {
    text = text.substr(bracket + 2);
  }
  if (text.starts_with("parse error at line")) {
    if (const auto colon = text.find(": "); colon != std::string::npos) {
      text = text.substr(colon + 2);
    }
  }
  return text;
}

/// Where the parser is while parsing, to name a key that appears twice.
class KeyPath {
 public:
  void open(bool is_array) { frames_.push_back({is_array, {}, {}, 0}); }
  void close()
  {
    frames_.pop_back();
    element_done();
  }
  void element_done()
  {
    if (!frames_.empty() && frames_.back().is_array) {
      ++frames_.back().index;
    }
  }
  /// False when `key` was already seen in the innermost object.
  bool key(const std::string& key)
  {
    if (frames_.empty()) {
      return true;
    }
    frames_.back().current = key;
    return frames_.back().keys.insert(key).second;
  }
  [[nodiscard]] std::string path() const
  {
    std::string out;
    for (const auto& frame : frames_) {
      if (frame.is_array) {
        out += fmt::format("[{}]", frame.index);
      } else {
        out += (out.empty() ? "" : ".") + frame.current;
      }
    }
    return out;
  }

 private:
  struct Frame {
    bool is_array;
    std::set<std::string> keys;
    std::string current;
    std::size_t index;
  };
  std::vector<Frame> frames_;
};

}  // namespace

JsonError::JsonError(std::string source, std::string field, std::string problem)
    : std::runtime_error(join_message(source, field, problem)),
      source_(std::move(source)),
      field_(std::move(field)),
      problem_(std::move(problem))
{
}

std::string describe(JsonType type)
{
  if (type == JsonType::any) {
    return "a value";
  }
  if (type == JsonType::string_array) {
    return "an array of strings";
  }
  const std::string_view name = name_of(type);
  return fmt::format(
      "{} {}", std::string_view("aeiou").find(name.front()) == std::string_view::npos ? "a" : "an", name);
}

Json parse_json_text(std::string_view text, const std::string& source)
{
  KeyPath where;
  Json::parser_callback_t track = [&](int /*depth*/, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        where.open(false);
        break;
      case Json::parse_event_t::array_start:
        where.open(true);
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        where.close();
        break;
      case Json::parse_event_t::value:
        where.element_done();
        break;
      case Json::parse_event_t::key:
        if (!where.key(parsed.get<std::string>())) {
          throw JsonError(source, where.path(), "appears twice");
        }
        break;
    }
    return true;
  };
  try {
    return Json::parse(text, track);
  } catch (const Json::parse_error& e) {
    const std::size_t end = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    const auto before = text.substr(0, end);
    const auto line = std::count(before.begin(), before.end(), '\n') + 1;
    const auto line_start = before.rfind('\n');
    const auto column = end - (line_start == std::string_view::npos ? 0 : line_start + 1) + 1;
    throw JsonError(
        source, "",
        fmt::format("line {}, column {}: not valid JSON ({})", line, column, parse_problem(e.what())));
  } catch (const Json::exception& e) {  // out_of_range: a number too large for a double
    throw JsonError(source, "", fmt::format("not valid JSON ({})", parse_problem(e.what())));
  }
}

Json read_json_file(const std::filesystem::path& path)
{
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw JsonError(path.string(), "", "no such file");
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in) {
    throw JsonError(path.string(), "", "cannot open");
  }
  return parse_json_text(text.str(), path.string());
}

ObjectReader::ObjectReader(const Json& object, std::string source, std::string path)
    : object_(&object), source_(std::move(source)), path_(std::move(path))
{
  if (!object.is_object()) {
    fail(fmt::format("expected an object, got {}", object.type_name()));
  }
}

std::string ObjectReader::field(std::string_view key) const
{
  return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
}

bool ObjectReader::contains(std::string_view key) const
{
  return object_->find(key) != object_->end();
}

void ObjectReader::fail(std::string_view key, const std::string& problem) const
{
  throw JsonError(source_, field(key), problem);
}

void ObjectReader::fail(const std::string& problem) const
{
  throw JsonError(source_, path_, problem);
}

const Json* ObjectReader::find(std::string_view key)
{
  read_.emplace(key);
  auto it = object_->find(key);
  return it == object_->end() ? nullptr : &*it;
}

void ObjectReader::expect(std::string_view key, const Json& value, JsonType type) const
{
  if (!has_type(value, type)) {
    fail(key, fmt::format("expected {}, got {}", describe(type), value.type_name()));
  }
  if (type == JsonType::string_array) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      if (!value[i].is_string()) {
        fail(fmt::format("{}[{}]", key, i), fmt::format("expected a string, got {}", value[i].type_name()));
      }
    }
  }
}

const Json& ObjectReader::value(std::string_view key)
{
  const Json* v = find(key);
  if (v == nullptr) {
    fail(key, "missing");
  }
  return *v;
}

const Json* ObjectReader::optional_value(std::string_view key)
{
  return find(key);
}

std::optional<double> ObjectReader::optional_number(std::string_view key, Range<double> range)
{
  const Json* v = find(key);
  if (v == nullptr) {
    return std::nullopt;
  }
  expect(key, *v, JsonType::number);
  const auto number = v->get<double>();
  if (!(number >= range.min && number <= range.max)) {
    fail(key, range_problem(number, range));
  }
  return number;
}

double ObjectReader::number(std::string_view key, Range<double> range)
{
  (void)value(key);
  return *optional_number(key, range);
}

double ObjectReader::number_or(std::string_view key, double fallback, Range<double> range)
{
  return optional_number(key, range).value_or(fallback);
}

std::optional<std::int64_t> ObjectReader::optional_integer(std::string_view key, Range<std::int64_t> range)
{
  const Json* v = find(key);
  if (v == nullptr) {
    return std::nullopt;
  }
  expect(key, *v, JsonType::integer);
  if (v->is_number_unsigned() && v->get<std::uint64_t>() > static_cast<std::uint64_t>(range.max)) {
    fail(key, range_problem(v->get<std::uint64_t>(), range));
  }
  const auto integer = v->get<std::int64_t>();
  if (integer < range.min || integer > range.max) {
    fail(key, range_problem(integer, range));
  }
  return integer;
}

std::int64_t ObjectReader::integer(std::string_view key, Range<std::int64_t> range)
{
  (void)value(key);
  return *optional_integer(key, range);
}

std::int64_t ObjectReader::integer_or(std::string_view key, std::int64_t fallback, Range<std::int64_t> range)
{
  return optional_integer(key, range).value_or(fallback);
}

std::optional<bool> ObjectReader::optional_boolean(std::string_view key)
{
  const Json* v = find(key);
  if (v == nullptr) {
    return std::nullopt;
  }
  expect(key, *v, JsonType::boolean);
  return v->get<bool>();
}

bool ObjectReader::boolean(std::string_view key)
{
  (void)value(key);
  return *optional_boolean(key);
}

bool ObjectReader::boolean_or(std::string_view key, bool fallback)
{
  return optional_boolean(key).value_or(fallback);
}

std::optional<std::string> ObjectReader::optional_string(std::string_view key)
{
  const Json* v = find(key);
  if (v == nullptr) {
    return std::nullopt;
  }
  expect(key, *v, JsonType::string);
  return v->get<std::string>();
}

std::string ObjectReader::string(std::string_view key)
{
  (void)value(key);
  return *optional_string(key);
}

std::string ObjectReader::string_or(std::string_view key, std::string fallback)
{
  return optional_string(key).value_or(std::move(fallback));
}

std::string ObjectReader::choice_or(std::string_view key, std::string fallback,
                                    std::initializer_list<std::string_view> choices)
{
  std::string value = string_or(key, std::move(fallback));
  if (std::find(choices.begin(), choices.end(), value) == choices.end()) {
    fail(key, fmt::format("\"{}\" is not one of {}", value, fmt::join(choices, ", ")));
  }
  return value;
}

std::optional<std::vector<std::string>> ObjectReader::optional_strings(std::string_view key)
{
  const Json* v = find(key);
  if (v == nullptr) {
    return std::nullopt;
  }
  expect(key, *v, JsonType::string_array);
  return v->get<std::vector<std::string>>();
}

ObjectReader ObjectReader::object(std::string_view key)
{
  return ObjectReader(value(key), source_, field(key));
}

std::optional<ObjectReader> ObjectReader::optional_object(std::string_view key)
{
  const Json* v = find(key);
  if (v == nullptr) {
    return std::nullopt;
  }
  return ObjectReader(*v, source_, field(key));
}

const Json& ObjectReader::entries()
{
  for (const auto& [key, v] : object_->items()) {
    read_.insert(key);
  }
  return *object_;
}

void ObjectReader::check(std::span<const FieldSpec> fields)
{
  for (const auto& item : object_->items()) {
    // Not a structured binding: clang 14 (the fuzz preset) cannot capture one in a lambda.
    const std::string& key = item.key();
    const bool declared =
        std::any_of(fields.begin(), fields.end(), [&](const FieldSpec& f) { return f.name == key; });
    if (!declared) {
      fail(key, "unknown key");
    }
  }
  for (const auto& f : fields) {
    if (const Json* v = find(f.name)) {
      expect(f.name, *v, f.type);
    } else if (f.required) {
      fail(f.name, "missing");
    }
  }
}

void ObjectReader::finish() const
{
  for (const auto& [key, v] : object_->items()) {
    if (!read_.contains(key)) {
      fail(key, "unknown key");
    }
  }
}

}  // namespace thermoform::base
