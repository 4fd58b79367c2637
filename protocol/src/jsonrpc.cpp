#include "thermoform/protocol/jsonrpc.hpp"

#include <fmt/format.h>

#include <cstdint>

#include "thermoform/protocol/framing.hpp"

namespace thermoform::protocol {

namespace {

Json parse_json_line(std::string_view line)
{
  if (!is_valid_utf8(line)) {
    throw RpcError(ErrorCode::parse_error, "message is not valid UTF-8");
  }
  try {
    return Json::parse(line);
  } catch (const Json::parse_error& e) {
    throw RpcError(ErrorCode::parse_error, fmt::format("message is not valid JSON (byte {})", e.byte));
  } catch (const Json::exception&) {  // out_of_range 406: a number too large for a double (a fuzz finding)
    throw RpcError(ErrorCode::parse_error, "message is not valid JSON (a number out of range)");
  }
}

bool valid_id(const Json& id)
{
  return id.is_string() || id.is_number_integer() || id.is_null();
}

const char* type_name(const Json& value)
{
  return value.type_name();
}

}  // namespace

Request parse_request(std::string_view line)
{
  const Json message = parse_json_line(line);
  if (!message.is_object()) {
    throw RpcError(ErrorCode::invalid_request, "request must be a JSON object (batches are not supported)");
  }
  Json id_for_reply = nullptr;
  if (auto it = message.find("id"); it != message.end() && valid_id(*it)) {
    id_for_reply = *it;
  }
  auto invalid = [&](const std::string& why) {
    return RpcError(ErrorCode::invalid_request, why, Json{{"id", id_for_reply}});
  };
  for (const auto& [key, value] : message.items()) {
    if (key != "jsonrpc" && key != "method" && key != "params" && key != "id") {
      throw invalid(fmt::format("unknown member \"{}\" in request", key));
    }
  }
  auto version = message.find("jsonrpc");
  if (version == message.end() || *version != "2.0") {
    throw invalid("\"jsonrpc\" must be \"2.0\"");
  }
  Request request;
  if (auto id = message.find("id"); id != message.end()) {
    if (!valid_id(*id)) {
      throw invalid(fmt::format("\"id\" must be a string, integer or null, not {}", type_name(*id)));
    }
    request.id = *id;
  }
  auto method = message.find("method");
  if (method == message.end() || !method->is_string()) {
    throw invalid("\"method\" must be a string");
  }
  request.method = method->get<std::string>();
  if (auto params = message.find("params"); params != message.end()) {
    if (!params->is_object() && !params->is_array()) {
      throw invalid(fmt::format("\"params\" must be an object or array, not {}", type_name(*params)));
    }
    request.params = *params;
  }
  return request;
}

Incoming parse_incoming(std::string_view line)
{
  const Json message = parse_json_line(line);
  // Compared as JSON, not read with value(): a "jsonrpc" that is not a string must not throw json's
  // type_error past the typed RpcError (a fuzz finding).
  if (!message.is_object() || !message.contains("jsonrpc") || message["jsonrpc"] != "2.0") {
    throw RpcError(ErrorCode::invalid_request, "not a JSON-RPC 2.0 message");
  }
  Incoming incoming;
  if (message.contains("method")) {
    incoming.notification = parse_request(line);
    return incoming;
  }
  Response response;
  response.id = message.value("id", Json(nullptr));
  if (auto result = message.find("result"); result != message.end()) {
    response.result = *result;
  } else if (auto error = message.find("error"); error != message.end() && error->is_object()) {
    const auto code = error->find("code");
    const auto text = error->find("message");
    if (code != error->end() && (!code->is_number_integer() || *code < INT32_MIN || *code > INT32_MAX)) {
      throw RpcError(ErrorCode::invalid_request, "\"error.code\" must be an integer");
    }
    if (text != error->end() && !text->is_string()) {
      throw RpcError(ErrorCode::invalid_request, "\"error.message\" must be a string");
    }
    response.error = RpcError(static_cast<ErrorCode>(code != error->end() ? code->get<int>() : -32603),
                              text != error->end() ? text->get<std::string>() : std::string("(no message)"),
                              error->value("data", Json(nullptr)));
  } else {
    throw RpcError(ErrorCode::invalid_request, "response has neither result nor error");
  }
  incoming.response = std::move(response);
  return incoming;
}

namespace {
std::string line_of(const Json& message)
{
  // Replacement of invalid UTF-8 keeps a stray byte in a path from aborting a reply.
  return message.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
}
}  // namespace

std::string make_request(const Json& id, std::string_view method, const Json& params)
{
  return line_of(Json{{"jsonrpc", "2.0"}, {"id", id}, {"method", method}, {"params", params}});
}

std::string make_result(const Json& id, const Json& result)
{
  return line_of(Json{{"jsonrpc", "2.0"}, {"id", id}, {"result", result}});
}

std::string make_error(const Json& id, ErrorCode code, std::string_view message, const Json& data)
{
  Json error{{"code", static_cast<int>(code)}, {"message", message}};
  if (!data.is_null()) {
    error["data"] = data;
  }
  return line_of(Json{{"jsonrpc", "2.0"}, {"id", id}, {"error", error}});
}

std::string make_notification(std::string_view method, const Json& params)
{
  return line_of(Json{{"jsonrpc", "2.0"}, {"method", method}, {"params", params}});
}

RpcError to_rpc_error(const base::JsonError& error, ErrorCode code)
{
  // The first segment is the reader's root ("params", "job"); data.field is the path below it.
  const std::string& path = error.field();
  const auto dot = path.find('.');
  const std::string field = dot == std::string::npos ? path : path.substr(dot + 1);
  return RpcError(code, error.what(), field.empty() ? Json(nullptr) : Json{{"field", field}});
}

}  // namespace thermoform::protocol
