#pragma once
// JSON-RPC 2.0 messages (https://www.jsonrpc.org/specification) and this project's error codes.

#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "thermoform/base/error_code.hpp"
#include "thermoform/base/strict_json.hpp"

namespace thermoform::protocol {

using Json = nlohmann::json;

/// The JSON-RPC error codes (standard and thermoformd's application codes, docs/protocol.md) are
/// values of the project's one error-code enum; base::name_of gives their symbolic names.
using ErrorCode = base::ErrorCode;

/// A failure to report to the client as a JSON-RPC error object.
class RpcError : public std::runtime_error {
 public:
  RpcError(ErrorCode code, const std::string& message, Json data = nullptr)
      : std::runtime_error(message), code_(code), data_(std::move(data))
  {
  }
  [[nodiscard]] ErrorCode code() const noexcept { return code_; }
  [[nodiscard]] const Json& data() const noexcept { return data_; }

 private:
  ErrorCode code_;
  Json data_;
};

/// A request (id present) or a notification (no id) as received.
struct Request {
  std::string method;
  Json params = Json::object();  ///< always an object or array (absent params -> {})
  std::optional<Json> id;        ///< string, number or null; nullopt for a notification
};

/// A response as received by a client.
struct Response {
  Json id;
  std::optional<Json> result;
  std::optional<RpcError> error;
};

/// Parses one framed line into a request. Throws RpcError: parse_error for invalid UTF-8 or
/// JSON, invalid_request for anything that is not a JSON-RPC 2.0 request (the error's data
/// carries the id when one could be read, so the reply can still be correlated).
[[nodiscard]] Request parse_request(std::string_view line);

/// One line received by a client: exactly one of the two is set.
struct Incoming {
  std::optional<Response> response;
  std::optional<Request> notification;
};

/// Parses one line received by a client: a response (has "id" and result/error) or a
/// notification (has "method"). Throws RpcError(parse_error / invalid_request).
[[nodiscard]] Incoming parse_incoming(std::string_view line);

/// Serialised messages, each a single line terminated by "\n".
[[nodiscard]] std::string make_request(const Json& id, std::string_view method, const Json& params);
[[nodiscard]] std::string make_result(const Json& id, const Json& result);
[[nodiscard]] std::string make_error(const Json& id, ErrorCode code, std::string_view message,
                                     const Json& data = nullptr);
[[nodiscard]] std::string make_notification(std::string_view method, const Json& params);

/// The RpcError for a document that failed base's strict reading (params, a job object): its one-line
/// message, and data.field the field path below the reader's root ("params.id" -> "id").
[[nodiscard]] RpcError to_rpc_error(const base::JsonError& error, ErrorCode code);

}  // namespace thermoform::protocol
