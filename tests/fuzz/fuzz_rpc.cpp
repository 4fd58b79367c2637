// The socket's framing and JSON-RPC parsing, as rpc_server.cpp and rpc_client use them: bytes in
// any chunking through LineSplitter, every line through parse_request and parse_incoming.
#include "thermoform/protocol/framing.hpp"
#include "thermoform/protocol/jsonrpc.hpp"

#include "fuzz_support.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  if (size == 0) {
    return 0;
  }
  // The first byte chooses the chunk size (1..256) so that split reads are exercised too; a small
  // cap keeps the oversized-line path reachable.
  const std::size_t chunk = std::size_t{data[0]} + 1;
  const auto bytes = fuzz::as_text(data + 1, size - 1);
  std::size_t lines = 0;
  std::size_t oversized = 0;
  constexpr std::size_t cap = 4096;
  protocol::LineSplitter splitter(
      [&](std::string_view line) {
        ++lines;
        if (line.size() > cap) {
          fuzz::contract_broken("framing", "a line above the cap was delivered");
        }
        fuzz::expect_clean<protocol::RpcError>([&] {
          const auto request = protocol::parse_request(line);
          if (!request.params.is_object() && !request.params.is_array()) {
            fuzz::contract_broken("parse_request", "params is neither object nor array");
          }
          (void)protocol::make_result(request.id.value_or(nullptr), request.params);
        });
        fuzz::expect_clean<protocol::RpcError>([&] {
          const auto incoming = protocol::parse_incoming(line);
          if (incoming.response.has_value() == incoming.notification.has_value()) {
            fuzz::contract_broken("parse_incoming", "not exactly one of response and notification");
          }
        });
      },
      [&] { ++oversized; }, cap);
  for (std::size_t at = 0; at < bytes.size(); at += chunk) {
    splitter.feed(bytes.substr(at, chunk));
  }
  if (splitter.pending_bytes() > cap + chunk) {
    fuzz::contract_broken("framing", "buffered more than the cap");
  }
  return 0;
}
