#pragma once
// The one error-code enum: the JSON-RPC codes thermoformd answers with and the kinds of failure a
// driver call meets. Its values are integers on the wire, so none may change.

#include <array>

#include "thermoform/base/enum_names.hpp"

namespace thermoform::base {

/// Error codes. The JSON-RPC ones are sent on the wire (docs/protocol.md lists them): the standard
/// codes of the JSON-RPC 2.0 spec and thermoformd's application codes in -32001..-32019, part of the
/// range -32000..-32099 the spec reserves for servers.
///
/// The driver failure kinds (-32020..-32029, same range) say what a driver call met, so that its caller
/// can decide (retry, stop the job, latch off); drivers::Error carries them. The daemon does not send
/// them: it answers a device failure with its own codes (a fault latch gives machine_faulted, a failed
/// preflight invalid_state).
enum class ErrorCode : int {
  // JSON-RPC, standard.
  parse_error = -32700,       ///< not JSON or not UTF-8
  invalid_request = -32600,   ///< not a JSON-RPC 2.0 request, or a line over 1 MiB
  method_not_found = -32601,  ///< unknown method
  invalid_params = -32602,    ///< a parameter missing or of the wrong type; the message names it
  internal_error = -32603,    ///< a daemon bug; the machine is driven safe
  // JSON-RPC, thermoformd's application codes.
  job_not_found = -32001,     ///< no job with that id
  invalid_state = -32002,     ///< the job or machine is not in a state that allows this
  machine_faulted = -32003,   ///< the fault latch is set; `machine.reset` first
  machine_busy = -32004,      ///< another job is forming
  profile_mismatch = -32005,  ///< the material changed since planning (content hash differs)
  unsafe_inputs = -32006,     ///< reset refused: e-stop pressed, container present, ...
  invalid_job = -32007,       ///< the job object failed validation; the message names the field
  device_error = -32008,      ///< the machine does not answer
  overloaded = -32009,        ///< the client's outgoing queue overflowed
  /// job.form of a plan whose findings waste a sheet (web, thin_sheet, unvented_pocket) without
  /// acknowledge_warnings; the error's data lists them
  unacknowledged_findings = -32010,
  // Driver failure kinds.
  timeout = -32020,  ///< the device did not answer within the response timeout
  disconnected =
      -32021,  ///< no connection (connecting failed, dropped, or waiting out the reconnect backoff)
  device_exception =
      -32022,  ///< the device answered with an exception (Modbus exception code in Error::detail_code)
  bad_reply = -32023,    ///< the device answered something that does not parse (CRC, framing, out of range)
  io_error = -32024,     ///< the OS refused (open, read, write on a port, chip or socket)
  unsupported = -32025,  ///< the machine has no such signal or feature (e.g. no device-side pulse limit)
  invalid_argument = -32026,  ///< the caller asked for something impossible (negative duration, ...)
  output_mismatch = -32027,   ///< an output reads back on while commanded off (stuck relay): stop the machine
  stale = -32028,             ///< a streaming sensor has sent no valid reading within its staleness limit
  interrupted = -32029,  ///< a scan given up between two bus transactions for the e-stop waiting behind it
};

/// The symbolic names ("invalid_params", "timeout"), for logs and the CLI's --json output; read them
/// with base::name_of / base::from_name.
constexpr std::array<EnumName<ErrorCode>, 25> enum_names(ErrorCode)
{
  using enum ErrorCode;
  return {{
      {parse_error, "parse_error"},
      {invalid_request, "invalid_request"},
      {method_not_found, "method_not_found"},
      {invalid_params, "invalid_params"},
      {internal_error, "internal_error"},
      {job_not_found, "job_not_found"},
      {invalid_state, "invalid_state"},
      {machine_faulted, "machine_faulted"},
      {machine_busy, "machine_busy"},
      {profile_mismatch, "profile_mismatch"},
      {unsafe_inputs, "unsafe_inputs"},
      {invalid_job, "invalid_job"},
      {device_error, "device_error"},
      {overloaded, "overloaded"},
      {unacknowledged_findings, "unacknowledged_findings"},
      {timeout, "timeout"},
      {disconnected, "disconnected"},
      {device_exception, "device_exception"},
      {bad_reply, "bad_reply"},
      {io_error, "io_error"},
      {unsupported, "unsupported"},
      {invalid_argument, "invalid_argument"},
      {output_mismatch, "output_mismatch"},
      {stale, "stale"},
      {interrupted, "interrupted"},
  }};
}

}  // namespace thermoform::base
